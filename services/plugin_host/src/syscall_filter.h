#pragma once
// The plugin host's system-call filter (seccomp, through libseccomp): installed on every thread of
// pmon-plugin-host once the plugin is loaded, before it serves a call (docs/isolation.md
// "System-call filter"). What a plugin needs to score and train — memory, threads, futexes,
// clocks, reading and writing the host's own sockets — stays allowed; what it could use to reach
// past its process answers EPERM, so the plugin sees an ordinary error and neither it nor the
// host is killed:
//   - files by name: open/openat/openat2/creat, and changing the file system (unlink, rename,
//     mkdir, rmdir, link, symlink, mknod, chmod, chown, truncate);
//   - new processes and programs: execve/execveat, fork/vfork, clone without CLONE_THREAD (clone3
//     answers ENOSYS, so that the C library makes threads with clone);
//   - the network: socket, connect, bind, listen, accept;
//   - other processes and the system: ptrace, process_vm_readv/writev, kill, mount, chroot,
//     setuid and the like, modules, namespaces, bpf, perf_event_open, keyctl, io_uring.
// Errors: INTERNAL naming the libseccomp call that failed (the host then refuses to serve).
// Threading: call once, from any thread; it applies to all (SCMP_FLTATR_CTL_TSYNC).
//
//   if (absl::Status s = InstallSyscallFilter(); !s.ok()) { /* report it in the Hello */ }

#include "absl/status/status.h"

namespace pmon::plugin_host {

absl::Status InstallSyscallFilter();

}  // namespace pmon::plugin_host
