// `pmon hmm fit` and `pmon hmm score` through the real `pmon` binary (PMON_CLI): a small
// MODEL.json and SEQS.csv written by the test, the `iteration <k> loglik <v> ms <t>` lines, a
// non-decreasing log-likelihood, score of the fitted model against the fit's own figures, and the
// errors for a bad model file and a bad CSV (exit code 2, the field named).
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include "pmon/hmm/gaussian_hmm.h"
#include "pmon/hmm/init.h"
#include "pmon/hmm/model_io.h"

namespace pmon::hmm {
namespace {

namespace fs = std::filesystem;

// Plain ML EM never decreases the likelihood; the sum of 300 frame terms of magnitude ~5 is exact
// to ~1e-13 relative, so a decrease beyond 1e-12 relative is a bug.
constexpr double kMonotoneSlack = 1e-12;
// `score` runs the scaled forward pass on the raw frames, the trainer the batched forward–backward
// on centred frames: the same quantity summed in another order, agreeing to ~1e-14 relative.
constexpr double kScoreAgreement = 1e-10;
constexpr int kIterations = 6;

struct CliRun {
  int exit_code = -1;
  std::string out, err;
};

std::string Slurp(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

class HmmCliTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("pmon_hmm_cli_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  fs::path Write(const std::string& name, const std::string& text) {
    const fs::path p = dir_ / name;
    std::ofstream(p) << text;
    return p;
  }

  CliRun Pmon(const std::string& args) {
    const fs::path out = dir_ / "stdout.txt", err = dir_ / "stderr.txt";
    const std::string cmd =
        std::string(PMON_CLI) + " " + args + " >" + out.string() + " 2>" + err.string();
    const int status = std::system(cmd.c_str());
    CliRun r;
    r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    r.out = Slurp(out);
    r.err = Slurp(err);
    return r;
  }

  // A 2-state, 2-dimensional ergodic start, hand-written as the format describes.
  static constexpr char kModel[] = R"({"format":"pmon.hmm.v1","states":2,"dim":2,
    "start":[0.6,0.4],
    "transitions":[[0.9,0.1],[0.2,0.8]],
    "means":[[-0.5,0.0],[1.5,1.0]],
    "covariances":[[[1.0,0.2],[0.2,1.0]],[[2.0,0.0],[0.0,0.5]]]})";

  // 20 sequences × 15 frames from a different known model, written as SEQS.csv.
  fs::path WriteData() {
    GaussianHmm truth;
    truth.start = Vector(2);
    truth.start << 0.5, 0.5;
    truth.transitions = Matrix(2, 2);
    truth.transitions << 0.8, 0.2, 0.3, 0.7;
    Vector m0(2), m1(2);
    m0 << -1.0, 0.5;
    m1 << 2.0, -0.5;
    truth.means = {m0, m1};
    Matrix c0(2, 2), c1(2, 2);
    c0 << 0.5, 0.1, 0.1, 0.4;
    c1 << 0.8, -0.2, -0.2, 0.6;
    truth.covariances = {c0, c1};
    const fs::path p = dir_ / "seqs.csv";
    EXPECT_TRUE(WriteSequencesCsv(p, Sample(truth, 20, 15, 7)).ok());
    return p;
  }

  fs::path dir_;
};

struct Line {
  int iteration;
  double loglik, ms;
};

std::vector<Line> IterationLines(const std::string& out) {
  static const std::regex kLine(R"(^iteration (\d+) loglik (\S+) ms (\S+)$)");
  std::vector<Line> lines;
  std::istringstream in(out);
  std::string s;
  while (std::getline(in, s)) {
    std::smatch m;
    EXPECT_TRUE(std::regex_match(s, m, kLine)) << "unexpected stdout line: " << s;
    if (m.empty()) continue;
    lines.push_back({std::stoi(m[1]), std::stod(m[2]), std::stod(m[3])});
  }
  return lines;
}

double ParseScore(const std::string& out) {
  static const std::regex kScore(R"(^loglik (\S+)\n$)");
  std::smatch m;
  EXPECT_TRUE(std::regex_match(out, m, kScore)) << out;
  return m.empty() ? NAN : std::stod(m[1]);
}

TEST_F(HmmCliTest, FitPrintsIterationsAndScoreMatches) {
  const fs::path model = Write("init.json", kModel), data = WriteData();
  const std::string common = "--model " + model.string() + " --data " + data.string() +
                             " --tolerance 0 --covariance full --threads 1";
  const CliRun fit = Pmon("hmm fit " + common + " --iterations " + std::to_string(kIterations) +
                          " --out " + (dir_ / "fitted.json").string());
  ASSERT_EQ(fit.exit_code, 0) << fit.err;
  const std::vector<Line> lines = IterationLines(fit.out);
  ASSERT_EQ(lines.size(), static_cast<std::size_t>(kIterations)) << fit.out;
  for (int k = 0; k < kIterations; ++k) {
    EXPECT_EQ(lines[k].iteration, k + 1);
    EXPECT_TRUE(std::isfinite(lines[k].loglik));
    EXPECT_GE(lines[k].ms, 0.0);
    if (k > 0) {
      EXPECT_GE(lines[k].loglik,
                lines[k - 1].loglik - kMonotoneSlack * std::abs(lines[k - 1].loglik))
          << "iteration " << k + 1;
    }
  }
  EXPECT_GT(lines.back().loglik, lines.front().loglik);  // EM moved away from the start

  // The written model is a valid pmon.hmm.v1 file.
  auto fitted = ReadModel(dir_ / "fitted.json");
  ASSERT_TRUE(fitted.ok()) << fitted.status();
  EXPECT_EQ(fitted->states(), 2);

  // score(fitted) is the log-likelihood of the model leaving iteration K: the fit's final figure
  // (stderr), and the first figure of iteration K+1 of the same fit run one iteration longer.
  const CliRun score =
      Pmon("hmm score --model " + (dir_ / "fitted.json").string() + " --data " + data.string());
  ASSERT_EQ(score.exit_code, 0) << score.err;
  const double s = ParseScore(score.out);
  std::smatch m;
  ASSERT_TRUE(std::regex_search(fit.err, m, std::regex(R"(final loglik (\S+))"))) << fit.err;
  EXPECT_NEAR(s, std::stod(m[1]), kScoreAgreement * std::abs(s));
  EXPECT_GE(s, lines.back().loglik - kMonotoneSlack * std::abs(s));

  const CliRun longer =
      Pmon("hmm fit " + common + " --iterations " + std::to_string(kIterations + 1) + " --out " +
           (dir_ / "longer.json").string());
  ASSERT_EQ(longer.exit_code, 0) << longer.err;
  const std::vector<Line> more = IterationLines(longer.out);
  ASSERT_EQ(more.size(), static_cast<std::size_t>(kIterations + 1));
  for (int k = 0; k < kIterations; ++k) EXPECT_EQ(more[k].loglik, lines[k].loglik) << k + 1;
  EXPECT_NEAR(more.back().loglik, s, kScoreAgreement * std::abs(s));
}

TEST_F(HmmCliTest, BadModelFileNamesTheField) {
  const fs::path data = WriteData(), out = dir_ / "out.json";
  struct Case {
    std::string text, field;
  };
  std::string bad_row = kModel;
  bad_row.replace(bad_row.find("[0.2,0.8]"), 9, "[0.2,0.7]");
  std::string bad_cov = kModel;
  bad_cov.replace(bad_cov.find("[[2.0,0.0],[0.0,0.5]]"), 21, "[[2.0,0.0],[0.0]]");
  std::string bad_format = kModel;
  bad_format.replace(bad_format.find("pmon.hmm.v1"), 11, "pmon.hmm.v9");
  const std::vector<Case> cases = {
      {bad_row, "transitions[1] (sum)"},
      {bad_cov, "covariances[1][1] (length)"},
      {bad_format, "format"},
      {R"({"format":"pmon.hmm.v1","states":2,"dim":2})", "start"},
      {std::string(kModel).substr(0, 60), "not valid JSON"},
  };
  for (const Case& c : cases) {
    const fs::path model = Write("bad.json", c.text);
    for (const std::string sub : {"fit", "score"}) {
      const std::string extra =
          sub == "fit" ? " --iterations 2 --out " + out.string() : std::string();
      const CliRun r =
          Pmon("hmm " + sub + " --model " + model.string() + " --data " + data.string() + extra);
      EXPECT_EQ(r.exit_code, 2) << sub << " " << c.field << ": " << r.err;
      EXPECT_NE(r.err.find(c.field), std::string::npos) << sub << ": " << r.err;
      EXPECT_NE(r.err.find(model.string()), std::string::npos) << r.err;  // which file
      EXPECT_TRUE(r.out.empty()) << r.out;
    }
  }
  EXPECT_FALSE(fs::exists(out));  // nothing written on an error
  const CliRun missing =
      Pmon("hmm score --model " + (dir_ / "nope.json").string() + " --data " + data.string());
  EXPECT_EQ(missing.exit_code, 2);
  EXPECT_NE(missing.err.find("cannot open model file"), std::string::npos) << missing.err;
}

TEST_F(HmmCliTest, BadCsvNamesTheField) {
  const fs::path model = Write("init.json", kModel);
  struct Case {
    std::string text, message;
  };
  const std::vector<Case> cases = {
      {"sequence,x0,x1\n0,1.0,2.0\n0,1.5,abc\n", ":3: x1 is not a finite number"},
      {"sequence,x0,y1\n0,1.0,2.0\n", ":1: column 3 is 'y1', expected 'x1'"},
      {"sequence,x0,x1\n0,1.0\n", ":2: expected 3 columns"},
      {"sequence,x0,x1\n0,1.0,2.0,3.0\n", ":2: more than 3 columns"},
      {"sequence,x0,x1\n0,1.0,inf\n", ":2: x1 is not a finite number"},
      {"sequence,x0,x1\n", "no frames"},
      {"sequence,x0,x1,x2\n0,1,2,3\n", "dim"},
  };
  for (const Case& c : cases) {
    const fs::path data = Write("bad.csv", c.text);
    for (const std::string sub : {"fit", "score"}) {
      const std::string extra =
          sub == "fit" ? " --iterations 2 --out " + (dir_ / "out.json").string() : std::string();
      const CliRun r =
          Pmon("hmm " + sub + " --model " + model.string() + " --data " + data.string() + extra);
      EXPECT_EQ(r.exit_code, 2) << sub << " " << c.text << ": " << r.err;
      EXPECT_NE(r.err.find(c.message), std::string::npos) << sub << ": " << r.err;
      EXPECT_TRUE(r.out.empty()) << r.out;
    }
  }
}

// The paper's training-set size (issue 18): 20 sequences × T = 4 frames of a 30-vector from a
// known 7-state model of the paper's topology, the Fig. 12 initial model, and 500 held-out
// sequences of the same model. Plain ML (--covariance full) stops with "not positive definite";
// the defaults (the plugin's prior + shrinkage + floor) finish, and on held-out data beat both the
// initial model and a λI floor alone, which fits the 20 sequences and collapses (docs/hmm.md).
TEST_F(HmmCliTest, FitDefaultsAreThePluginsRegularisationOnThePapersTwentySequences) {
  constexpr int kDim = 30;
  std::mt19937_64 rng(11);
  std::normal_distribution<double> normal(0.0, 1.0);
  GaussianHmm truth = PaperTopology();
  for (int j = 0; j < kPaperStates; ++j) {
    Vector mean(kDim);
    Matrix a(kDim, kDim);
    for (int i = 0; i < kDim; ++i) mean[i] = 1.5 * normal(rng);
    for (int i = 0; i < kDim * kDim; ++i) a(i) = normal(rng);
    truth.means.push_back(mean);
    truth.covariances.push_back(a * a.transpose() / kDim + 0.5 * Matrix::Identity(kDim, kDim));
  }
  const SequenceSet train = Sample(truth, 20, 4, 12);
  const fs::path init = dir_ / "init.json", data = dir_ / "train.csv", held = dir_ / "held.csv";
  auto initial = InitPaper(PaperTopology(), train, TrainOptions{});
  ASSERT_TRUE(initial.ok()) << initial.status();
  ASSERT_TRUE(WriteModel(init, *initial).ok());
  ASSERT_TRUE(WriteSequencesCsv(data, train).ok());
  ASSERT_TRUE(WriteSequencesCsv(held, Sample(truth, 500, 4, 13)).ok());
  const std::string common = "--model " + init.string() + " --data " + data.string() +
                             " --iterations 100 --tolerance 1e-4 --threads 1 --json";
  auto held_out = [&](const fs::path& model) {
    const CliRun r = Pmon("hmm score --json --model " + model.string() + " --data " + held.string());
    EXPECT_EQ(r.exit_code, 0) << r.err;
    std::smatch m;
    return std::regex_search(r.out, m, std::regex(R"("loglik":([^,]+),)")) ? std::stod(m[1]) : NAN;
  };

  const CliRun ml = Pmon("hmm fit " + common + " --covariance full --out " +
                         (dir_ / "ml.json").string());
  EXPECT_EQ(ml.exit_code, 1);
  EXPECT_NE(ml.err.find("not positive definite"), std::string::npos) << ml.err;

  const CliRun def = Pmon("hmm fit " + common + " --out " + (dir_ / "default.json").string());
  ASSERT_EQ(def.exit_code, 0) << def.err;
  const CliRun floor = Pmon("hmm fit " + common + " --covariance floor --covariance-floor 0.1 " +
                            "--out " + (dir_ / "floor.json").string());
  ASSERT_EQ(floor.exit_code, 0) << floor.err;

  const double l_init = held_out(init), l_default = held_out(dir_ / "default.json"),
               l_floor = held_out(dir_ / "floor.json");
  std::printf("held-out loglik (500 x T=4): initial %.1f, default %.1f, floor 0.1 %.1f\n", l_init,
              l_default, l_floor);
  EXPECT_GT(l_default, l_init);
  EXPECT_GT(l_default, l_floor);
}

}  // namespace
}  // namespace pmon::hmm
