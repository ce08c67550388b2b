#include "pmon/hmm/model_io.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "pmon/hmm/init.h"

namespace pmon::hmm {
namespace {
namespace fs = std::filesystem;

GaussianHmm Model() {
  GaussianHmm m = PaperTopology();
  for (int j = 0; j < 7; ++j) {
    m.means.push_back(Vector::LinSpaced(3, 0.1 * j, 1.0 / (j + 3)));
    Matrix c = Matrix::Identity(3, 3) * (1.0 / 3.0 + j);
    c(0, 1) = c(1, 0) = 0.1 / 7.0;
    m.covariances.push_back(c);
  }
  return m;
}

TEST(ModelIoTest, JsonRoundTripIsBitExact) {
  const GaussianHmm m = Model();
  auto back = ModelFromJson(ModelToJson(m));
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->start, m.start);
  EXPECT_EQ(back->transitions, m.transitions);
  EXPECT_EQ(back->final, m.final);
  for (int j = 0; j < 7; ++j) {
    EXPECT_EQ(back->means[j], m.means[j]);
    EXPECT_EQ(back->covariances[j], m.covariances[j]);
  }
}

TEST(ModelIoTest, ErrorsNameTheField) {
  std::string j = ModelToJson(Model());
  auto at = j.find("\"states\":7");
  ASSERT_NE(at, std::string::npos);
  std::string bad = j;
  bad.replace(at, 10, "\"states\":6");
  auto r = ModelFromJson(bad);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("start (length)"), std::string::npos) << r.status();

  r = ModelFromJson("{\"format\":\"x\"}");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("format"), std::string::npos) << r.status();
  r = ModelFromJson("{");
  EXPECT_FALSE(r.ok());
}

// Issue 17: a size beyond int is refused whole, not read modulo 2^32 (dim = 2^32 + 2 was 2).
TEST(ModelIoTest, SizesBeyondIntAreRefusedNotWrapped) {
  const std::string j = ModelToJson(Model());
  for (const char* key : {"dim", "states"}) {
    const std::string k = std::string("\"") + key + "\":";
    const auto at = j.find(k);
    ASSERT_NE(at, std::string::npos) << key;
    const auto end = j.find_first_of(",}", at);
    for (const char* v : {"4294967298", "18446744073709551615", "-1", "0", "2.5"}) {
      std::string bad = j;
      bad.replace(at + k.size(), end - at - k.size(), v);
      const auto r = ModelFromJson(bad);
      ASSERT_FALSE(r.ok()) << key << " = " << v;
      EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument);
      EXPECT_EQ(std::string(r.status().message()),
                std::string(key) + " = " + v + ". Violated constraint: an integer in [1, 2147483647]");
    }
  }
}

TEST(ModelIoTest, CsvRoundTrip) {
  const SequenceSet data = Sample(Model(), 5, 6, 3);
  const fs::path p = fs::temp_directory_path() / "pmon_hmm_io_test.csv";
  ASSERT_TRUE(WriteSequencesCsv(p, data).ok());
  auto back = ReadSequencesCsv(p);
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->offsets, data.offsets);
  EXPECT_EQ(back->frames, data.frames);
  {
    std::ofstream out(p);
    out << "sequence,x0,x1\na,1,2\na,3,oops\n";
  }
  auto bad = ReadSequencesCsv(p);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find(":3: x1"), std::string::npos) << bad.status();
  fs::remove(p);
}

}  // namespace
}  // namespace pmon::hmm
