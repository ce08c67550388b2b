// The file is read into memory and handed to libelf with elf_memory: no mapping of the library,
// and the bounds below are checked against the bytes actually read, so a truncated file is an
// error here rather than a SIGBUS later.
#include "pmon/framework/elf_check.h"

#include <gelf.h>
#include <libelf.h>

#include <cstring>
#include <fstream>
#include <iterator>
#include <memory>
#include <optional>
#include <string>

namespace pmon {
namespace fs = std::filesystem;
namespace {

// This host: the class, byte order and machine of the running executable's own ELF header, so
// every architecture Debian builds for is covered without a table of them.
struct HostElf {
  int elf_class = ELFCLASSNONE, data = ELFDATANONE, machine = EM_NONE;
};
const HostElf& Host() {
  static const HostElf host = [] {
    HostElf h;
    std::ifstream in("/proc/self/exe", std::ios::binary);
    unsigned char head[EI_NIDENT + 4] = {};
    if (in.read(reinterpret_cast<char*>(head), sizeof head)) {
      h.elf_class = head[EI_CLASS];
      h.data = head[EI_DATA];
      // e_machine follows e_type (2 bytes) after the identification, in the host's byte order.
      std::uint16_t m = 0;
      std::memcpy(&m, head + EI_NIDENT + 2, 2);
      h.machine = m;
    }
    return h;
  }();
  return host;
}

std::string MachineName(int m) {
  switch (m) {
    case EM_X86_64: return "EM_X86_64";
    case EM_AARCH64: return "EM_AARCH64";
    case EM_386: return "EM_386";
    case EM_ARM: return "EM_ARM";
    case EM_RISCV: return "EM_RISCV";
    case EM_PPC64: return "EM_PPC64";
    case EM_S390: return "EM_S390";
    default: return "machine " + std::to_string(m);
  }
}

struct ElfCloser {
  void operator()(Elf* e) const { elf_end(e); }
};

// One library file in memory with libelf over it.
struct ElfImage {
  std::string bytes;
  std::unique_ptr<Elf, ElfCloser> elf;
  GElf_Ehdr ehdr{};
};

absl::Status Truncated(const fs::path& file, const std::string& what, std::uint64_t end,
                       std::size_t size) {
  return absl::DataLossError(file.string() + " is truncated: " + what + " ends at byte " +
                             std::to_string(end) + ", the file has " + std::to_string(size) +
                             " bytes");
}

// Opens and checks everything up to (not including) the symbols.
absl::StatusOr<ElfImage> Open(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) return absl::NotFoundError("cannot open plugin file " + file.string());
  ElfImage img;
  img.bytes.assign(std::istreambuf_iterator<char>(in), {});
  const std::string& b = img.bytes;
  const std::size_t size = b.size();
  if (size < SELFMAG || std::memcmp(b.data(), ELFMAG, SELFMAG) != 0) {
    return absl::InvalidArgumentError(file.string() +
                                      " is not a loadable shared library (no ELF header)");
  }
  if (size < EI_NIDENT) return Truncated(file, "the ELF identification", EI_NIDENT, size);
  const auto ident = reinterpret_cast<const unsigned char*>(b.data());
  const HostElf& host = Host();
  auto bits = [](int c) { return c == ELFCLASS64 ? "64" : c == ELFCLASS32 ? "32" : "unknown"; };
  if (ident[EI_CLASS] != host.elf_class) {
    return absl::InvalidArgumentError(file.string() + " is not a loadable shared library: ELF class " +
                                      bits(ident[EI_CLASS]) + "-bit, this host is " +
                                      bits(host.elf_class) + "-bit");
  }
  if (ident[EI_DATA] != host.data) {
    return absl::InvalidArgumentError(file.string() +
                                      " is not a loadable shared library: byte order differs "
                                      "from this host's");
  }
  const std::size_t ehdr_size = host.elf_class == ELFCLASS64 ? sizeof(Elf64_Ehdr) : sizeof(Elf32_Ehdr);
  if (size < ehdr_size) return Truncated(file, "the ELF header", ehdr_size, size);
  elf_version(EV_CURRENT);
  img.elf.reset(elf_memory(img.bytes.data(), size));
  if (!img.elf || elf_kind(img.elf.get()) != ELF_K_ELF ||
      gelf_getehdr(img.elf.get(), &img.ehdr) == nullptr) {
    return absl::InvalidArgumentError(file.string() + " is not a loadable shared library: " +
                                      elf_errmsg(-1));
  }
  const GElf_Ehdr& h = img.ehdr;
  if (h.e_machine != host.machine) {
    return absl::InvalidArgumentError(file.string() + " is not a loadable shared library: built for " +
                                      MachineName(h.e_machine) + ", this host is " +
                                      MachineName(host.machine));
  }
  if (h.e_type != ET_DYN) {
    return absl::InvalidArgumentError(file.string() +
                                      " is not a loadable shared library: ELF type " +
                                      std::to_string(h.e_type) + ", not ET_DYN");
  }
  // Program headers and what dlopen maps.
  const std::uint64_t ph_end = h.e_phoff + std::uint64_t{h.e_phnum} * h.e_phentsize;
  if (ph_end > size) return Truncated(file, "the program header table", ph_end, size);
  for (int i = 0; i < h.e_phnum; ++i) {
    GElf_Phdr ph;
    if (gelf_getphdr(img.elf.get(), i, &ph) == nullptr) {
      return absl::DataLossError(file.string() + ": program header " + std::to_string(i) +
                                 " unreadable: " + elf_errmsg(-1));
    }
    const std::uint64_t end = ph.p_offset + ph.p_filesz;
    if (end > size) {
      return Truncated(file, "segment " + std::to_string(i) + " (type " + std::to_string(ph.p_type) + ")",
                       end, size);
    }
  }
  // Section headers (the symbols are found through them).
  // The count from the header itself: libelf reports no sections at all for a table cut short.
  // e_shnum = 0 with a table means extended numbering (the count is in section 0), libelf's to read.
  const std::uint64_t sh_end_min = h.e_shoff + std::uint64_t{h.e_shentsize};
  if (h.e_shoff != 0 && sh_end_min > size) {
    return Truncated(file, "the section header table", sh_end_min, size);
  }
  std::size_t shnum = h.e_shnum;
  if (shnum == 0 && h.e_shoff != 0 && elf_getshdrnum(img.elf.get(), &shnum) != 0) {
    return absl::DataLossError(file.string() + ": section headers unreadable: " + elf_errmsg(-1));
  }
  const std::uint64_t sh_end = h.e_shoff + std::uint64_t{shnum} * h.e_shentsize;
  if (shnum > 0 && sh_end > size) return Truncated(file, "the section header table", sh_end, size);
  for (Elf_Scn* scn = elf_nextscn(img.elf.get(), nullptr); scn != nullptr;
       scn = elf_nextscn(img.elf.get(), scn)) {
    GElf_Shdr sh;
    if (gelf_getshdr(scn, &sh) == nullptr) {
      return absl::DataLossError(file.string() + ": a section header is unreadable: " +
                                 elf_errmsg(-1));
    }
    if (sh.sh_type == SHT_NOBITS) continue;
    const std::uint64_t end = sh.sh_offset + sh.sh_size;
    if (end > size) {
      return Truncated(file, "section " + std::to_string(elf_ndxscn(scn)), end, size);
    }
  }
  return img;
}

// The dynamic symbol `name`, defined (not an import), or nullopt.
struct FoundSymbol {
  GElf_Sym sym;
};
std::optional<FoundSymbol> FindDynamic(const ElfImage& img, std::string_view name) {
  for (Elf_Scn* scn = elf_nextscn(img.elf.get(), nullptr); scn != nullptr;
       scn = elf_nextscn(img.elf.get(), scn)) {
    GElf_Shdr sh;
    if (gelf_getshdr(scn, &sh) == nullptr || sh.sh_type != SHT_DYNSYM || sh.sh_entsize == 0) {
      continue;
    }
    Elf_Data* data = elf_getdata(scn, nullptr);
    if (data == nullptr) continue;
    const std::size_t n = sh.sh_size / sh.sh_entsize;
    for (std::size_t i = 0; i < n; ++i) {
      GElf_Sym sym;
      if (gelf_getsym(data, static_cast<int>(i), &sym) == nullptr) continue;
      if (sym.st_shndx == SHN_UNDEF) continue;
      const char* s = elf_strptr(img.elf.get(), sh.sh_link, sym.st_name);
      if (s != nullptr && name == s) return FoundSymbol{sym};
    }
  }
  return std::nullopt;
}

absl::Status NoSymbol(const fs::path& file, std::string_view symbol) {
  return absl::InvalidArgumentError(file.string() + " is not a pmon monitor plugin (no " +
                                    std::string(symbol) + " symbol)");
}

}  // namespace

absl::Status CheckPluginElf(const fs::path& file,
                            std::initializer_list<std::string_view> required_symbols) {
  absl::StatusOr<ElfImage> img = Open(file);
  if (!img.ok()) return img.status();
  for (std::string_view s : required_symbols) {
    if (!FindDynamic(*img, s)) return NoSymbol(file, s);
  }
  return absl::OkStatus();
}

absl::StatusOr<std::uint32_t> ReadElfUint32Symbol(const fs::path& file, std::string_view symbol) {
  absl::StatusOr<ElfImage> img = Open(file);
  if (!img.ok()) return img.status();
  const std::optional<FoundSymbol> f = FindDynamic(*img, symbol);
  if (!f) return NoSymbol(file, symbol);
  // At least 4 bytes, not exactly: AddressSanitizer pads instrumented globals with a redzone
  // (the symbol then spans 32 bytes), and the value is its first 4.
  if (f->sym.st_size < sizeof(std::uint32_t)) {
    return absl::InvalidArgumentError(file.string() + ": symbol " + std::string(symbol) + " is " +
                                      std::to_string(f->sym.st_size) + " bytes, not at least 4");
  }
  Elf_Scn* scn = elf_getscn(img->elf.get(), f->sym.st_shndx);
  GElf_Shdr sh;
  if (scn == nullptr || gelf_getshdr(scn, &sh) == nullptr || f->sym.st_value < sh.sh_addr ||
      f->sym.st_value + sizeof(std::uint32_t) > sh.sh_addr + sh.sh_size) {
    return absl::InvalidArgumentError(file.string() + ": symbol " + std::string(symbol) +
                                      " lies outside its section");
  }
  if (sh.sh_type == SHT_NOBITS) return 0u;  // zero-initialised
  const std::uint64_t at = sh.sh_offset + (f->sym.st_value - sh.sh_addr);
  std::uint32_t v = 0;
  std::memcpy(&v, img->bytes.data() + at, sizeof v);  // Open checked the section is in the file
  return v;
}

}  // namespace pmon
