#include "pmon/eval/sha256.h"

#include <gtest/gtest.h>

#include <fstream>

namespace pmon::eval {
namespace {

// FIPS 180-2 appendix B vectors, and the padding edge cases (55, 56 and 64 bytes).
TEST(Sha256, KnownVectors) {
  EXPECT_EQ(Sha256Hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(Sha256Hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(Sha256Hex("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
  EXPECT_EQ(Sha256Hex(std::string(55, 'a')),
            "9f4390f8d30c2dd92ec9f095b65e2b9ae9b0a925a5258e241c9f1e910f734318");
  EXPECT_EQ(Sha256Hex(std::string(56, 'a')),
            "b35439a4ac6f0948b6d6f9e3c6af0f5f590ce20f1bde7090ef7970686ec6738a");
  EXPECT_EQ(Sha256Hex(std::string(64, 'a')),
            "ffe054fe7ae0cb6dc65c3af9b61d5209f439851db43d0ba5997337df154668eb");
  EXPECT_EQ(Sha256Hex(std::string(1000000, 'a')),
            "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
}

// A file longer than the 64 KiB read size: the streamed digest equals the in-memory one, which the
// FIPS vectors above pin.
TEST(Sha256, FileDigestIsTheDigestOfItsBytes) {
  const auto path = std::filesystem::temp_directory_path() / "pmon_eval_sha_file_test.bin";
  std::string bytes(200003, '\0');
  for (std::size_t i = 0; i < bytes.size(); ++i) bytes[i] = static_cast<char>((i * 131) % 251);
  std::ofstream(path, std::ios::binary) << bytes;
  const absl::StatusOr<std::string> got = Sha256HexOfFile(path);
  ASSERT_TRUE(got.ok()) << got.status();
  EXPECT_EQ(*got, Sha256Hex(bytes));
  std::filesystem::remove(path);
  EXPECT_EQ(Sha256HexOfFile(path).status().code(), absl::StatusCode::kNotFound);
}

TEST(Sha256, VerifiesAgainstAList) {
  const auto dir = std::filesystem::temp_directory_path() / "pmon_eval_sha_test";
  std::filesystem::create_directories(dir);
  std::ofstream(dir / "a.data") << "abc";
  std::ofstream(dir / "SHA256SUMS")
      << "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad  a.data\n"
      << "0000000000000000000000000000000000000000000000000000000000000000  b.data\n";
  std::ofstream(dir / "b.data") << "abc";
  EXPECT_TRUE(VerifySha256Sums(dir / "a.data", dir / "SHA256SUMS").ok());
  const absl::Status bad = VerifySha256Sums(dir / "b.data", dir / "SHA256SUMS");
  EXPECT_EQ(bad.code(), absl::StatusCode::kDataLoss) << bad;
  EXPECT_NE(bad.message().find("ba7816bf"), std::string::npos) << bad;
  EXPECT_EQ(VerifySha256Sums(dir / "c.data", dir / "SHA256SUMS").code(),
            absl::StatusCode::kNotFound);
  EXPECT_EQ(VerifySha256Sums(dir / "a.data", dir / "NOSUMS").code(), absl::StatusCode::kNotFound);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace pmon::eval
