#include "syscall_filter.h"

#include <errno.h>
#include <sched.h>
#include <seccomp.h>

#include <cstring>
#include <memory>
#include <string>

namespace pmon::plugin_host {
namespace {

// Each answers EPERM. A name this libseccomp or architecture does not know is skipped.
constexpr const char* kDenied[] = {
    // files by name, and changes to the file system
    "open", "openat", "openat2", "creat", "name_to_handle_at", "open_by_handle_at", "truncate",
    "unlink", "unlinkat", "rename", "renameat", "renameat2", "mkdir", "mkdirat", "rmdir", "link",
    "linkat", "symlink", "symlinkat", "mknod", "mknodat", "chmod", "fchmodat", "chown", "lchown",
    "fchownat", "fchown", "fchmod",
    // programs and processes
    "execve", "execveat", "fork", "vfork",
    // the network
    "socket", "connect", "bind", "listen", "accept", "accept4",
    // other processes and the system
    "ptrace", "process_vm_readv", "process_vm_writev", "kill", "mount", "umount2", "chroot",
    "pivot_root", "setuid", "setgid", "setreuid", "setregid", "setresuid", "setresgid",
    "setgroups", "init_module", "finit_module", "delete_module", "reboot", "swapon", "swapoff",
    "sethostname", "setdomainname", "unshare", "setns", "bpf", "perf_event_open", "keyctl",
    "add_key", "request_key", "userfaultfd", "io_uring_setup", "io_uring_enter",
    "io_uring_register", "acct", "quotactl", "kexec_load", "kexec_file_load"};

struct Releaser {
  void operator()(void* ctx) const { seccomp_release(static_cast<scmp_filter_ctx>(ctx)); }
};

absl::Status Failed(const char* call, int rc, const std::string& what = "") {
  return absl::InternalError(std::string("plugin host: syscall filter: ") + call +
                             (what.empty() ? "" : " " + what) + ": " + std::strerror(-rc));
}

}  // namespace

absl::Status InstallSyscallFilter() {
  std::unique_ptr<void, Releaser> ctx(seccomp_init(SCMP_ACT_ALLOW));
  if (!ctx) return absl::InternalError("plugin host: syscall filter: seccomp_init failed");
  if (int rc = seccomp_attr_set(ctx.get(), SCMP_FLTATR_CTL_TSYNC, 1); rc != 0) {
    return Failed("seccomp_attr_set(TSYNC)", rc);
  }
  for (const char* name : kDenied) {
    const int nr = seccomp_syscall_resolve_name(name);
    if (nr == __NR_SCMP_ERROR) continue;
    if (int rc = seccomp_rule_add(ctx.get(), SCMP_ACT_ERRNO(EPERM), nr, 0); rc != 0) {
      return Failed("seccomp_rule_add", rc, name);
    }
  }
  // clone makes threads (CLONE_THREAD set) and processes (not set): only threads. clone3 passes its
  // flags in memory, which a filter cannot read: ENOSYS, and glibc falls back to clone.
  if (int rc = seccomp_rule_add(ctx.get(), SCMP_ACT_ERRNO(EPERM), SCMP_SYS(clone), 1,
                                SCMP_A0(SCMP_CMP_MASKED_EQ, CLONE_THREAD, 0));
      rc != 0) {
    return Failed("seccomp_rule_add", rc, "clone");
  }
  const int clone3 = seccomp_syscall_resolve_name("clone3");
  if (clone3 != __NR_SCMP_ERROR) {
    if (int rc = seccomp_rule_add(ctx.get(), SCMP_ACT_ERRNO(ENOSYS), clone3, 0); rc != 0) {
      return Failed("seccomp_rule_add", rc, "clone3");
    }
  }
  if (int rc = seccomp_load(ctx.get()); rc != 0) return Failed("seccomp_load", rc);
  return absl::OkStatus();
}

}  // namespace pmon::plugin_host
