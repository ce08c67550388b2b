#include "pmon/framework/dataset.h"

#include <google/protobuf/util/delimited_message_util.h>
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>

#include "pmon/framework/model_blob.h"

namespace pmon {
namespace {
namespace fs = std::filesystem;

fs::path TempDir() {
  fs::path d = fs::temp_directory_path() /
               ("pmon_dataset_test_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) +
                "_" + ::testing::UnitTest::GetInstance()->current_test_info()->name());
  fs::create_directories(d);
  return d;
}

Dataset Small() {
  Dataset d;
  d.header.set_sample_rate_hz(500);
  d.header.set_task("mini");
  d.header.add_event_names("a");
  d.header.add_event_names("b");
  for (int k = 0; k < 3; ++k) {
    pmon::v1::EventExample e;
    e.set_event(k == 2 ? "b" : "a");
    e.set_id("ex" + std::to_string(k));
    e.set_onset_index(1);
    std::vector<Sample> s(4);
    for (int i = 0; i < 4; ++i) {
      s[i].stamp_ns = i * 2'000'000;
      s[i].wrench = {double(i), double(k), 0, 0, 0, 0.5};
    }
    AppendSamples(s, e.mutable_samples());
    d.examples.push_back(e);
  }
  return d;
}

TEST(DatasetTest, WriteReadRoundTrip) {
  const fs::path f = TempDir() / "small.pmds";
  ASSERT_TRUE(WriteDataset(f, Small()).ok());
  EXPECT_FALSE(fs::exists(f.string() + ".tmp"));
  auto d = ReadDataset(f);
  ASSERT_TRUE(d.ok()) << d.status();
  EXPECT_EQ(d->header.format(), kDatasetFormat);
  ASSERT_EQ(d->examples.size(), 3u);
  const auto s = ToSamples(d->examples[2].samples());
  EXPECT_EQ(s[3].wrench[kFx], 3.0);
  EXPECT_EQ(s[3].wrench[kFy], 2.0);
  EXPECT_FALSE(s[3].has_motion());
  const auto counts = CountPerEvent(*d);
  EXPECT_EQ(counts[0], (std::pair<std::string, int>{"a", 2}));
  EXPECT_EQ(counts[1], (std::pair<std::string, int>{"b", 1}));
}

TEST(DatasetTest, TruncatedFileIsDataLoss) {
  const fs::path f = TempDir() / "t.pmds";
  ASSERT_TRUE(WriteDataset(f, Small()).ok());
  fs::resize_file(f, fs::file_size(f) - 5);
  auto d = ReadDataset(f);
  ASSERT_FALSE(d.ok());
  EXPECT_EQ(d.status().code(), absl::StatusCode::kDataLoss);
  EXPECT_NE(d.status().message().find("example 2"), std::string::npos);
}

std::string Bytes(const fs::path& f) {
  std::ifstream in(f, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

void Put(const fs::path& f, const std::string& bytes) {
  std::ofstream(f, std::ios::binary | std::ios::trunc) << bytes;
}

// Where each record of a file lies, read from the layout in dataset.h (varint length, message,
// in PMONDS02 a 4-byte CRC-32), apart from the reader under test.
struct Span {
  std::size_t at, prefix, size;  // record start, varint bytes, message bytes
};
std::vector<Span> Records(const std::string& b, bool checksummed) {
  std::vector<Span> out;
  std::size_t at = 8;
  while (at < b.size()) {
    std::size_t n = 0, k = 0;
    for (int shift = 0;; shift += 7, ++k) {
      const auto c = static_cast<unsigned char>(b.at(at + k));
      n |= std::size_t{c & 0x7fu} << shift;
      if (!(c & 0x80)) break;
    }
    out.push_back({at, k + 1, n});
    at += k + 1 + n + (checksummed ? 4 : 0);
  }
  EXPECT_EQ(at, b.size());
  return out;
}

std::uint32_t StoredCrc(const std::string& b, std::size_t at) {
  std::uint32_t v = 0;
  for (int k = 3; k >= 0; --k) v = v << 8 | static_cast<unsigned char>(b.at(at + k));
  return v;
}

std::string Hex(std::uint32_t v) {
  char s[11];
  std::snprintf(s, sizeof(s), "0x%08x", v);
  return s;
}

// A file of the first framing, as the writer before checksums wrote it (protobuf's own
// delimited writer).
void WriteV1(const fs::path& f, const Dataset& d) {
  std::ofstream out(f, std::ios::binary | std::ios::trunc);
  out.write("PMONDS01", 8);
  pmon::v1::DatasetHeader h = d.header;
  h.set_format(kDatasetFormat);
  h.set_version(1);
  ASSERT_TRUE(google::protobuf::util::SerializeDelimitedToOstream(h, &out));
  for (const auto& e : d.examples) {
    ASSERT_TRUE(google::protobuf::util::SerializeDelimitedToOstream(e, &out));
  }
}

TEST(DatasetTest, EveryRecordCarriesTheCrc32OfItsLengthAndMessage) {
  const fs::path f = TempDir() / "c.pmds";
  ASSERT_TRUE(WriteDataset(f, Small()).ok());
  const std::string b = Bytes(f);
  ASSERT_EQ(b.substr(0, 8), "PMONDS02");
  const std::vector<Span> r = Records(b, true);
  ASSERT_EQ(r.size(), 4u);  // the header and three examples
  for (const Span& s : r) {
    EXPECT_EQ(StoredCrc(b, s.at + s.prefix + s.size),
              Crc32(std::string_view(b).substr(s.at, s.prefix + s.size)))
        << "record at byte " << s.at;
  }
  pmon::v1::EventExample e;
  ASSERT_TRUE(e.ParseFromString(b.substr(r[2].at + r[2].prefix, r[2].size)));
  EXPECT_EQ(e.id(), "ex1");
}

// Issue 17: a flipped bit used to train silently. Now it is DATA_LOSS naming the file, the
// example, its record and its first byte; the same flip in a PMONDS01 file still reads.
TEST(DatasetTest, AFlippedBitInAnExampleIsDataLossNamingIt) {
  const fs::path dir = TempDir();
  ASSERT_TRUE(WriteDataset(dir / "a.pmds", Small()).ok());
  std::string b = Bytes(dir / "a.pmds");
  const Span ex1 = Records(b, true)[2];
  // The message ends with its id (tag, length, "ex1"); before it is the last tz, 0.5, whose
  // little-endian bytes end E0 3F. Its lowest bit there makes it 0.53125, a valid example.
  const std::size_t tz = ex1.at + ex1.prefix + ex1.size - 5 - 2;
  ASSERT_EQ(static_cast<unsigned char>(b[tz]), 0xE0);
  b[tz] ^= 0x01;
  Put(dir / "flipped.pmds", b);
  const auto d = ReadDataset(dir / "flipped.pmds");
  ASSERT_FALSE(d.ok());
  EXPECT_EQ(d.status().code(), absl::StatusCode::kDataLoss);
  const std::size_t end = ex1.at + ex1.prefix + ex1.size;
  EXPECT_EQ(d.status().message(),
            (dir / "flipped.pmds").string() + ": example 1: checksum mismatch (stored " +
                Hex(StoredCrc(b, end)) + ", computed " +
                Hex(Crc32(std::string_view(b).substr(ex1.at, end - ex1.at))) +
                ") (record 2 at byte " + std::to_string(ex1.at) + ")");

  // The first framing has no checksum: the same flip is a valid, different example.
  WriteV1(dir / "v1.pmds", Small());
  std::string v1 = Bytes(dir / "v1.pmds");
  const Span old = Records(v1, false)[2];
  ASSERT_EQ(static_cast<unsigned char>(v1[old.at + old.prefix + old.size - 7]), 0xE0);
  v1[old.at + old.prefix + old.size - 7] ^= 0x01;
  Put(dir / "v1.pmds", v1);
  const auto silent = ReadDataset(dir / "v1.pmds");
  ASSERT_TRUE(silent.ok()) << silent.status();
  EXPECT_EQ(ToSamples(silent->examples[1].samples())[3].wrench[kTz], 0.53125);
}

TEST(DatasetTest, AFlippedBitInTheHeaderOrALengthIsDataLoss) {
  const fs::path dir = TempDir();
  ASSERT_TRUE(WriteDataset(dir / "a.pmds", Small()).ok());
  const std::string good = Bytes(dir / "a.pmds");
  const std::vector<Span> r = Records(good, true);
  std::string b = good;
  b[r[0].at + r[0].prefix + 2] ^= 0x01;
  Put(dir / "h.pmds", b);
  auto d = ReadDataset(dir / "h.pmds");
  EXPECT_EQ(d.status().code(), absl::StatusCode::kDataLoss);
  EXPECT_NE(d.status().message().find(": header: checksum mismatch"), std::string::npos)
      << d.status();
  EXPECT_NE(d.status().message().find("(record 0 at byte 8)"), std::string::npos) << d.status();
  // A length prefix one smaller: the checksum is read from the wrong bytes.
  b = good;
  b[r[3].at] = static_cast<char>(b[r[3].at] - 1);
  Put(dir / "n.pmds", b);
  d = ReadDataset(dir / "n.pmds");
  EXPECT_EQ(d.status().code(), absl::StatusCode::kDataLoss);
  EXPECT_NE(d.status().message().find(": example 2: "), std::string::npos) << d.status();
  // The checksum itself flipped.
  b = good;
  b[r[1].at + r[1].prefix + r[1].size] ^= 0x80;
  Put(dir / "c.pmds", b);
  d = ReadDataset(dir / "c.pmds");
  EXPECT_EQ(d.status().code(), absl::StatusCode::kDataLoss);
  EXPECT_NE(d.status().message().find(": example 0: checksum mismatch"), std::string::npos)
      << d.status();
}

TEST(DatasetTest, AFirstFramingFileStillReads) {
  const fs::path f = TempDir() / "v1.pmds";
  WriteV1(f, Small());
  auto d = ReadDataset(f);
  ASSERT_TRUE(d.ok()) << d.status();
  ASSERT_EQ(d->examples.size(), 3u);
  EXPECT_EQ(d->examples[2].id(), "ex2");
  EXPECT_EQ(ToSamples(d->examples[2].samples())[3].wrench[kFx], 3.0);
  // Written back, it is PMONDS02 and reads the same.
  ASSERT_TRUE(WriteDataset(f, *d).ok());
  EXPECT_EQ(Bytes(f).substr(0, 8), "PMONDS02");
  auto again = ReadDataset(f);
  ASSERT_TRUE(again.ok()) << again.status();
  EXPECT_EQ(again->examples[2].SerializeAsString(), d->examples[2].SerializeAsString());
  // Cut short, the first framing is DATA_LOSS as before.
  WriteV1(f, Small());
  fs::resize_file(f, fs::file_size(f) - 5);
  EXPECT_EQ(ReadDataset(f).status().code(), absl::StatusCode::kDataLoss);
}

TEST(DatasetTest, ACutInTheChecksumOrAfterTheMagicIsDataLoss) {
  const fs::path f = TempDir() / "t.pmds";
  ASSERT_TRUE(WriteDataset(f, Small()).ok());
  const std::int64_t last = static_cast<std::int64_t>(Records(Bytes(f), true)[3].at);
  fs::resize_file(f, fs::file_size(f) - 2);
  auto d = ReadDataset(f);
  EXPECT_EQ(d.status().code(), absl::StatusCode::kDataLoss);
  EXPECT_NE(d.status().message().find(": example 2: truncated (2 of the 4 bytes of its checksum) "
                                      "(record 3 at byte " +
                                      std::to_string(last) + ")"),
            std::string::npos)
      << d.status();
  Put(f, "PMONDS02");
  d = ReadDataset(f);
  EXPECT_EQ(d.status().code(), absl::StatusCode::kDataLoss);
  EXPECT_NE(d.status().message().find(": header: truncated"), std::string::npos) << d.status();
}

// Writers put the examples first, so an entry after a trial record is named as a trial record.
TEST(DatasetTest, ADamagedEntryAfterATrialRecordIsNamedAsOne) {
  const fs::path dir = TempDir();
  Dataset d = Small();
  for (const char* name : {"t0", "t1"}) {
    pmon::v1::TrialRecord& r = d.records.emplace_back();
    r.set_trial(name);
    *r.mutable_samples() = d.examples[0].samples();
  }
  ASSERT_TRUE(WriteDataset(dir / "r.pmds", d).ok());
  auto back = ReadDataset(dir / "r.pmds");
  ASSERT_TRUE(back.ok()) << back.status();
  ASSERT_EQ(back->records.size(), 2u);
  std::string b = Bytes(dir / "r.pmds");
  const Span t1 = Records(b, true)[5];
  b[t1.at + t1.prefix + 1] ^= 0x04;
  Put(dir / "r.pmds", b);
  const auto s = ReadDataset(dir / "r.pmds").status();
  EXPECT_EQ(s.code(), absl::StatusCode::kDataLoss);
  EXPECT_NE(s.message().find(": trial record 1: checksum mismatch"), std::string::npos) << s;
  EXPECT_NE(s.message().find("(record 5 at byte " + std::to_string(t1.at) + ")"),
            std::string::npos)
      << s;
}

TEST(DatasetTest, ForeignFileIsRejected) {
  const fs::path f = TempDir() / "x.pmds";
  std::ofstream(f) << "hello, world";
  EXPECT_EQ(ReadDataset(f).status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(ReadDataset(TempDir() / "nope.pmds").status().code(), absl::StatusCode::kNotFound);
}

TEST(DatasetTest, BadExamplesNameTheField) {
  Dataset d = Small();
  d.examples[1].set_event("zzz");
  EXPECT_NE(ValidateExample(d.examples[1], d.header).message().find("event = 'zzz'"),
            std::string::npos);
  pmon::v1::SensorBatch b = Small().examples[0].samples();
  b.set_fy(2, std::numeric_limits<double>::infinity());
  auto s = ValidateBatch(b);
  EXPECT_NE(s.message().find("sample 2: fy = inf"), std::string::npos) << s.message();
  b = Small().examples[0].samples();
  b.set_stamp_ns(3, 0);
  EXPECT_NE(ValidateBatch(b).message().find("sample 3: stamp_ns"), std::string::npos);
  b = Small().examples[0].samples();
  b.mutable_tz()->RemoveLast();
  EXPECT_NE(ValidateBatch(b).message().find("batch.tz has 3 values for 4 stamps"),
            std::string::npos);
}

TEST(DatasetTest, MotionStartAfterTheOnsetIsRejected) {
  Dataset d = Small();
  d.examples[0].set_motion_start_index(2);  // onset_index is 1
  const auto s = ValidateExample(d.examples[0], d.header);
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("motion_start_index = 2"), std::string::npos) << s.message();
  d.examples[0].set_motion_start_index(1);
  EXPECT_TRUE(ValidateExample(d.examples[0], d.header).ok());
}

// An example with two force steps in Fy: one during the hold (k = 100, before the motion starts at
// 300) and one at the "event" (k = 400, onset 405).
pmon::v1::EventExample TwoSteps(int motion_start) {
  pmon::v1::EventExample e;
  e.set_event("a");
  e.set_onset_index(405);
  e.set_motion_start_index(motion_start);
  std::vector<Sample> s(800);
  for (int i = 0; i < 800; ++i) {
    s[i].stamp_ns = i * 2'000'000LL;
    s[i].wrench = {0, (i >= 100 ? 10.0 : 0.0) + (i >= 400 ? 10.0 : 0.0), 0, 0, 0, 0};
  }
  AppendSamples(s, e.mutable_samples());
  return e;
}

TEST(DatasetTest, PlaceWindowIgnoresTriggersBeforeTheMotion) {
  DetectorConfig c;
  c.delta_t_s = 0.02;  // 10 samples
  c.delta_f = 100.0;   // a 10 N step is 500 N/s
  c.holdoff_samples = 500;
  EventDetector d(c);
  WindowPlacement p{&c, 250, 100};
  // Motion starts at 300: the hold's step (k = 100) is ignored and its hold-off (to 600) ends at
  // the motion's start, so the event's step triggers at its first sample.
  pmon::v1::EventExample e = TwoSteps(300);
  std::vector<Sample> s = ToSamples(e.samples());
  EXPECT_EQ(PlaceWindow(e, s, d, p, 256), 400);
  // Without a motion start the hold's step is the first trigger, but it is earlier than
  // onset − 250 and its hold-off swallows the event's step: no trigger in range.
  e.set_motion_start_index(0);
  EXPECT_EQ(PlaceWindow(e, s, d, p, 256), -1);
  // A wider range takes the hold's step.
  WindowPlacement wide{&c, 350, 100};
  EXPECT_EQ(PlaceWindow(e, s, d, wide, 256), 100);
  // The feature stage's length bounds late triggers: 800 − 450 = 350 < 400.
  e.set_motion_start_index(300);
  EXPECT_EQ(PlaceWindow(e, s, d, p, 450), -1);
}

TEST(DatasetTest, CsvRoundTripAndErrors) {
  const fs::path dir = TempDir();
  SignalRecord rec;
  rec.sample_rate_hz = 500;
  for (int i = 0; i < 5; ++i) {
    Sample s;
    s.stamp_ns = i * 2'000'000;
    s.wrench = {0.1 * i, -1.0, 2.0, 0, 0, 1.0 / 3};
    rec.samples.push_back(s);
  }
  ASSERT_TRUE(WriteCsv(dir / "a.csv", rec).ok());
  auto back = ReadCsv(dir / "a.csv", 500);
  ASSERT_TRUE(back.ok()) << back.status();
  ASSERT_EQ(back->samples.size(), 5u);
  EXPECT_EQ(back->samples[4].wrench[kTz], 1.0 / 3);  // 17 digits round-trip exactly
  std::ofstream(dir / "b.csv") << "stamp_ns,fx,fy,fz,tx,ty,tz\n0,1,2,3,4,5,x\n";
  auto bad = ReadCsv(dir / "b.csv", 500);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("row 2: tz = 'x'"), std::string::npos);
  std::ofstream(dir / "c.csv") << "stamp_ns,fx,fy,fz,tx,ty\n";
  EXPECT_NE(ReadCsv(dir / "c.csv", 500).status().message().find("missing column tz"),
            std::string::npos);
}

// Issue 17: values a log cannot hold are refused naming the row, the column and the rule.
TEST(DatasetTest, CsvRefusesNanInfinityOverflowAndTrailingText) {
  const fs::path dir = TempDir();
  const std::pair<const char*, const char*> bad[] = {
      {"0,nan,0,0,0,0,0", "row 2: fx = 'nan'. Violated constraint: finite"},
      {"0,0,1e400,0,0,0,0", "row 2: fy = '1e400'. Violated constraint: finite"},
      {"0,0,0,-inf,0,0,0", "row 2: fz = '-inf'. Violated constraint: finite"},
      {"0,0,0,0,1.5abc,0,0", "row 2: tx = '1.5abc' is not a number"},
      {"99999999999999999999,0,0,0,0,0,0",
       "row 2: stamp_ns = '99999999999999999999'. Violated constraint: an integer in int64"},
      {"12x,0,0,0,0,0,0", "row 2: stamp_ns = '12x'. Violated constraint: an integer in int64"},
  };
  for (const auto& [row, message] : bad) {
    std::ofstream(dir / "bad.csv") << "stamp_ns,fx,fy,fz,tx,ty,tz\n" << row << "\n";
    const auto r = ReadCsv(dir / "bad.csv", 500);
    ASSERT_FALSE(r.ok()) << row;
    EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument) << row;
    EXPECT_EQ(std::string(r.status().message()), (dir / "bad.csv").string() + ": " + message);
  }
  // nan in a motion column is "not recorded"; inf is not.
  std::ofstream(dir / "m.csv") << "stamp_ns,fx,fy,fz,tx,ty,tz,x\n0,1,2,3,4,5,6,nan\n2000000,1,2,3,4,5,6,inf\n";
  const auto m = ReadCsv(dir / "m.csv", 500);
  ASSERT_FALSE(m.ok());
  EXPECT_NE(m.status().message().find("row 3: x = 'inf'. Violated constraint: finite, or nan"),
            std::string::npos)
      << m.status();
}

}  // namespace
}  // namespace pmon
