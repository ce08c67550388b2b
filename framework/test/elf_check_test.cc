// The file checks made before dlopen (elf_check.h), on the real centroid test plugin and on
// damaged copies of it: truncated at several places, another machine, another ELF type.
#include "pmon/framework/elf_check.h"

#include <elf.h>
#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include "pmon/framework/monitor_plugin.h"
#include "pmon/framework/plugin_loader.h"

namespace pmon {
namespace {
namespace fs = std::filesystem;

const fs::path kDir = PMON_TEST_PLUGIN_DIR;
constexpr std::string_view kVersion = "pmon_monitor_api_version";
constexpr std::string_view kFactory = "pmon_create_monitor";

std::string Bytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

class ElfCheckTest : public ::testing::Test {
 protected:
  void SetUp() override {
    scratch_ = fs::temp_directory_path() / ("pmon_elf_check_" + std::to_string(::getpid()));
    fs::create_directories(scratch_);
    good_ = Bytes(kDir / "libpmon_centroid.so");
    ASSERT_GT(good_.size(), sizeof(Elf64_Ehdr));
  }
  void TearDown() override { fs::remove_all(scratch_); }

  fs::path Write(const std::string& name, const std::string& bytes) {
    const fs::path p = scratch_ / name;
    std::ofstream(p, std::ios::binary) << bytes;
    return p;
  }
  Elf64_Ehdr Header() const {
    Elf64_Ehdr h;
    std::memcpy(&h, good_.data(), sizeof h);
    return h;
  }

  fs::path scratch_;
  std::string good_;
};

TEST_F(ElfCheckTest, TheRealPluginPassesAndItsVersionIsReadFromTheFile) {
  EXPECT_TRUE(CheckPluginElf(kDir / "libpmon_centroid.so", {kVersion, kFactory}).ok());
  auto v = ReadElfUint32Symbol(kDir / "libpmon_centroid.so", kVersion);
  ASSERT_TRUE(v.ok()) << v.status();
  EXPECT_EQ(*v, kMonitorApiVersion);
  auto other = ReadElfUint32Symbol(kDir / "libpmon_wrong_version.so", kVersion);
  ASSERT_TRUE(other.ok()) << other.status();
  EXPECT_EQ(*other, kMonitorApiVersion + 1000);
}

TEST_F(ElfCheckTest, ALibraryWithoutThePluginSymbolsIsNamedAsSuch) {
  const absl::Status s = CheckPluginElf(kDir / "libpmon_not_a.so", {kVersion, kFactory});
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("not a pmon monitor plugin (no pmon_monitor_api_version symbol)"),
            std::string::npos)
      << s;
}

TEST_F(ElfCheckTest, TruncatedCopiesAreDataLossAtEveryCut) {
  const Elf64_Ehdr h = Header();
  // Inside the header, inside the program headers, in the middle of the segments, just before the
  // section headers, one byte short of the end.
  for (std::size_t cut : {std::size_t{40}, static_cast<std::size_t>(h.e_phoff + 10),
                          good_.size() / 2, static_cast<std::size_t>(h.e_shoff),
                          good_.size() - 1}) {
    SCOPED_TRACE(cut);
    const fs::path p = Write("libpmon_cut.so", good_.substr(0, cut));
    const absl::Status s = CheckPluginElf(p, {kVersion, kFactory});
    EXPECT_EQ(s.code(), absl::StatusCode::kDataLoss) << s;
    EXPECT_NE(s.message().find("is truncated"), std::string::npos) << s;
    EXPECT_NE(s.message().find("the file has " + std::to_string(cut) + " bytes"), std::string::npos)
        << s;
  }
}

TEST_F(ElfCheckTest, AnotherMachineAnotherTypeAndNoMagicAreRefused) {
  std::string arm = good_;
  const std::uint16_t aarch64 = EM_AARCH64, riscv = EM_RISCV;
  std::memcpy(arm.data() + offsetof(Elf64_Ehdr, e_machine),
              Header().e_machine == EM_AARCH64 ? &riscv : &aarch64, 2);
  absl::Status s = CheckPluginElf(Write("libpmon_arm.so", arm), {kVersion, kFactory});
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("built for EM_"), std::string::npos) << s;
  EXPECT_NE(s.message().find("this host is EM_"), std::string::npos) << s;

  std::string exec = good_;
  const std::uint16_t et_exec = ET_EXEC;
  std::memcpy(exec.data() + offsetof(Elf64_Ehdr, e_type), &et_exec, 2);
  s = CheckPluginElf(Write("libpmon_exec.so", exec), {kVersion, kFactory});
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("not ET_DYN"), std::string::npos) << s;

  std::string bits32 = good_;
  bits32[EI_CLASS] = ELFCLASS32;
  s = CheckPluginElf(Write("libpmon_32.so", bits32), {kVersion, kFactory});
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("ELF class 32-bit"), std::string::npos) << s;

  s = CheckPluginElf(Write("libpmon_empty.so", ""), {kVersion, kFactory});
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("no ELF header"), std::string::npos) << s;
  EXPECT_EQ(CheckPluginElf(scratch_ / "libpmon_gone.so", {kVersion}).code(),
            absl::StatusCode::kNotFound);
}

// Through the loader: a truncated copy of a good plugin is refused before dlopen (which would map
// it and fault on the missing pages), and a wrong API version before its code runs.
TEST_F(ElfCheckTest, TheLoaderRefusesATruncatedPluginBeforeLoadingIt) {
  Write("libpmon_half.so", good_.substr(0, good_.size() / 2));
  PluginLoader loader({scratch_, kDir});
  auto half = loader.LoadByName("half");
  EXPECT_EQ(half.status().code(), absl::StatusCode::kDataLoss) << half.status();
  EXPECT_EQ(loader.Validate(scratch_ / "libpmon_half.so").code(), absl::StatusCode::kDataLoss);
  EXPECT_EQ(loader.Validate(kDir / "libpmon_wrong_version.so").code(),
            absl::StatusCode::kFailedPrecondition);
  EXPECT_TRUE(loader.Validate(kDir / "libpmon_centroid.so").ok());
  auto path = loader.Locate("centroid");
  ASSERT_TRUE(path.ok()) << path.status();
  EXPECT_EQ(path->filename(), "libpmon_centroid.so");
}

}  // namespace
}  // namespace pmon
