// pmon hmm fit|score|sample: a general Gaussian-HMM command line over pmon::hmm_core, for use on
// its own and for comparison with other toolkits (docs/hmm.md).
//   pmon hmm fit --model INIT.json --data SEQS.csv --iterations K [--tolerance X]
//                [--covariance shrinkage|floor|diagonal|full] [--prior-frames P] [--shrinkage S]
//                [--covariance-floor X] [--threads N] --out MODEL.json
//   pmon hmm score --model MODEL.json --data SEQS.csv
//   pmon hmm sample --model M.json --sequences S --length T --seed X --out SEQS.csv
//   pmon hmm anytime --train A.pmds --test B.pmds [--task FILE] [--config FILE] [--json]
// fit, score and sample take --json: one JSON object on stdout instead of the text lines.
// `anytime` trains the "hmm" plugin on every window of A (loaded through the PluginLoader, with the
// feature stage, pretrigger and hmm configuration of an eval configuration file, the same path as
// `pmon eval --train/--test`: eval::LoadSimEvalConfig, MakeFeatureStage, BuildWindows), then
// recognises every window of B from its first t of T feature frames (the plugin's
// "anytime_frames" = t; terminal weights only at t = T) and prints the accuracy for t = 1 … T.
// With --covariance full and --tolerance 0 fit is plain maximum-likelihood EM for exactly K
// iterations (full covariance, every parameter re-estimated, δ too when "final" is given).
#include <time.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <nlohmann/json.hpp>

#include "commands.h"
#include "pmon/eval/sim_eval.h"
#include "pmon/framework/dataset.h"
#include "pmon/framework/features.h"
#include "pmon/framework/plugin_loader.h"
#include "pmon/framework/task_model.h"
#include "pmon/hmm/baum_welch.h"
#include "pmon/hmm/gaussian_hmm.h"
#include "pmon/hmm/model_io.h"
#include "pmon/paths/paths.h"

namespace pmon::cli {
namespace {

struct AnytimeArgs {
  std::string train, test, task = paths::DataFile(paths::kDefaultTask).string(), config;
  std::vector<std::string> plugin_dirs;
  bool json = false;
};

struct AnytimePoint {
  int frames = 0, n = 0, correct = 0;
  double confidence_sum = 0, cpu_us_sum = 0;
};

double ThreadCpuUs() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec * 1e6 + ts.tv_nsec * 1e-3;
}

// Returns the process exit code: 0 ok, 1 training/recognition failed, 2 bad input.
int RunAnytime(const AnytimeArgs& a) {
  auto fail = [](int code, const absl::Status& s) { return Fail("pmon hmm anytime", s, code); };
  eval::SimEvalConfig cfg;
  if (!a.config.empty()) {
    auto c = eval::LoadSimEvalConfig(ConfigFile(a.config));
    if (!c.ok()) return fail(2, c.status());
    cfg = *c;
  }
  LogStart({{"config", cfg.source}, {"train", a.train}, {"test", a.test}, {"task", a.task}});
  auto task = TaskModel::FromTextFile(a.task);
  if (!task.ok()) return fail(2, task.status());
  auto train_data = ReadDataset(a.train);
  if (!train_data.ok()) return fail(2, train_data.status());
  auto test_data = ReadDataset(a.test);
  if (!test_data.ok()) return fail(2, test_data.status());
  auto stage = MakeFeatureStage(cfg.features_json, train_data->header.sample_rate_hz());
  if (!stage.ok()) return fail(2, stage.status());
  auto train = BuildWindows(*train_data, *task, **stage, cfg.pretrigger);
  if (!train.ok()) return fail(2, train.status());
  auto test = BuildWindows(*test_data, *task, **stage, cfg.pretrigger);
  if (!test.ok()) return fail(2, test.status());
  const int frames = (*stage)->frames();

  PluginLoader loader(PluginDirs(a.plugin_dirs));
  auto loaded = loader.LoadByName("hmm");
  if (!loaded.ok()) return fail(2, loaded.status());
  GuardedMonitor mon(loaded->plugin);
  const auto it = cfg.monitor_config.find("hmm");
  nlohmann::json conf = nlohmann::json::parse(
      it == cfg.monitor_config.end() ? std::string("{}") : it->second, nullptr, false);
  if (!conf.is_object())
    return fail(2, absl::InvalidArgumentError("hmm configuration: not a JSON object"));
  if (auto s = mon.Configure(conf.dump(), *task); !s.ok()) return fail(2, s);
  const double train_t0 = RunSeconds();
  auto report = mon.Train(TrainingSet{train->windows});
  if (!report.ok()) return fail(1, report.status());
  service::Log(service::LogLevel::kInfo, "training_done",
               {{"plugin", "hmm"},
                {"windows", train->windows.size()},
                {"seconds", RoundedSeconds(RunSeconds() - train_t0)}});
  auto blob = mon.SaveModel();
  if (!blob.ok()) return fail(1, blob.status());

  std::vector<AnytimePoint> points;
  std::vector<double> scores;
  for (int t = 1; t <= frames; ++t) {
    conf["anytime_frames"] = t;
    if (auto s = mon.Configure(conf.dump(), *task); !s.ok()) return fail(1, s);
    if (auto s = mon.LoadModel(*blob); !s.ok()) return fail(1, s);
    AnytimePoint p;
    p.frames = t;
    for (const LabelledWindow& w : test->windows) {
      const auto adm = task->Admissible(task->event_from(w.event));
      scores.assign(adm.size(), 0.0);
      Recognition r;
      r.log_scores = scores;
      const double t0 = ThreadCpuUs();
      const RecognizeCode code = mon.Recognize(w.window, adm, r);
      p.cpu_us_sum += ThreadCpuUs() - t0;
      if (code != RecognizeCode::kOk) {
        return fail(1, absl::InternalError(std::string("Recognize: ") + RecognizeCodeName(code)));
      }
      ++p.n;
      if (r.best >= 0) {
        p.correct += adm[r.best] == w.event;
        p.confidence_sum += r.confidence;
      }
    }
    points.push_back(p);
  }

  const double rate = train_data->header.sample_rate_hz();
  // The feature frames are consecutive windows of samples_needed / T samples after the onset.
  const double ms_per_frame = 1e3 * (*stage)->samples_needed() / frames / rate;
  auto accuracy = [](const AnytimePoint& p) { return static_cast<double>(p.correct) / p.n; };
  auto done = [&] {
    return LogDone(kExitOk, {{"test_windows", test->windows.size()},
                             {"frames", frames},
                             {"accuracy_first_frame", accuracy(points.front())},
                             {"accuracy_all_frames", accuracy(points.back())}});
  };
  if (a.json) {
    nlohmann::json j;
    j["train"] = a.train;
    j["test"] = a.test;
    j["train_windows"] = train->windows.size();
    j["test_windows"] = test->windows.size();
    j["frames"] = frames;
    j["ms_per_frame"] = ms_per_frame;
    j["config"] = cfg.source;
    j["hmm"] = conf;
    j["hmm"].erase("anytime_frames");
    for (const AnytimePoint& p : points) {
      j["points"].push_back({{"t", p.frames},
                             {"n", p.n},
                             {"correct", p.correct},
                             {"accuracy", static_cast<double>(p.correct) / p.n},
                             {"mean_confidence", p.confidence_sum / p.n},
                             {"mean_recognize_cpu_us", p.cpu_us_sum / p.n}});
    }
    std::cout << j.dump() << "\n";
    return done();
  }
  std::printf("hmm plugin, anytime recognition: trained on %s (%zu windows), tested on %s (%zu)\n",
              a.train.c_str(), train->windows.size(), a.test.c_str(), test->windows.size());
  std::printf("configuration: %s; %s\n", cfg.source.c_str(), report->summary.c_str());
  std::printf("%3s %10s %10s %9s %11s %12s\n", "t", "data (ms)", "accuracy", "correct",
              "confidence", "cpu us/win");
  for (const AnytimePoint& p : points) {
    std::printf("%3d %10.0f %9.1f%% %4d/%-4d %11.3f %12.1f\n", p.frames, p.frames * ms_per_frame,
                100.0 * p.correct / p.n, p.correct, p.n, p.confidence_sum / p.n,
                p.cpu_us_sum / p.n);
  }
  return done();
}

}  // namespace

void AddHmmCommands(CLI::App& app) {
  CLI::App* hmm = app.add_subcommand("hmm", "Gaussian HMMs: Baum-Welch fit, scoring, sampling");
  hmm->require_subcommand(1);

  struct FitArgs {
    std::string model, data, out;
    int iterations = 0;
    double tolerance = 0.0;
    // The hmm plugin's defaults (plugins/hmm/src/hmm_plugin.cc, docs/hmm.md): a prior of 30
    // pseudo-frames toward the pooled covariance, shrinkage 0.3 toward the diagonal, a 1e-3 floor.
    std::string covariance = "shrinkage";
    double shrinkage = 0.3;
    double prior_frames = 30.0;
    double floor = 1e-3;
    int threads = 0;
    bool json = false;
  };
  auto fa = std::make_shared<FitArgs>();
  CLI::App* fit = hmm->add_subcommand("fit", "Baum-Welch from an initial model");
  fit->add_option("--model", fa->model, "Initial model (MODEL.json format)")->required();
  fit->add_option("--data", fa->data, "Training sequences (SEQS.csv)")->required();
  fit->add_option("--iterations", fa->iterations, "Maximum EM iterations K")
      ->required()
      ->check(CLI::PositiveNumber);
  fit->add_option("--tolerance", fa->tolerance,
                  "Stop when |S^k - S^(k-1)| <= X·|S^(k-1)| (0 = run all K)")
      ->check(CLI::NonNegativeNumber);
  fit->add_option("--covariance", fa->covariance,
                  "Covariance re-estimation, as the hmm plugin's \"covariance\": shrinkage (prior "
                  "+ shrinkage + floor, the plugin's default), floor (ML + floor), diagonal "
                  "(diagonal ML + floor) or full (plain maximum likelihood: no prior, shrinkage or "
                  "floor)")
      ->check(CLI::IsMember({"shrinkage", "floor", "diagonal", "full"}))
      ->capture_default_str();
  fit->add_option("--prior-frames", fa->prior_frames,
                  "--covariance shrinkage: pseudo-frames of the prior toward the pooled covariance")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  fit->add_option("--shrinkage", fa->shrinkage,
                  "--covariance shrinkage: Σ ← (1−s)·Σ + s·diag(Σ) after the prior")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  fit->add_option("--covariance-floor", fa->floor,
                  "Add X·I to every re-estimated covariance (all but --covariance full)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  fit->add_option("--threads", fa->threads, "E-step threads (0 = all cores)")
      ->check(CLI::Range(0, 256));
  fit->add_option("--out", fa->out, "Trained model (MODEL.json)")->required();
  fit->add_flag("--json", fa->json,
                "Print {\"iterations\":[{\"iteration\",\"loglik\",\"ms\"}],"
                "\"final_loglik\",\"converged\",\"kernels\",\"out\"} instead of the "
                "iteration lines");
  OnRun(fit, [fa]() {
    if (auto s = CheckOutputFile("--out", fa->out); !s.ok()) return Fail("pmon hmm fit", s, 2);
    LogStart({{"model", fa->model},
              {"data", fa->data},
              {"covariance", fa->covariance},
              {"max_iterations", fa->iterations}});
    auto model = hmm::ReadModel(fa->model);
    if (!model.ok()) {
      return Fail("pmon hmm fit", model.status(), 2);
    }
    auto data = hmm::ReadSequencesCsv(fa->data);
    if (!data.ok()) {
      return Fail("pmon hmm fit", data.status(), 2);
    }
    hmm::TrainOptions o;
    o.max_iterations = fa->iterations;
    o.tolerance = fa->tolerance;
    // The plugin's mapping of its "covariance" choice onto the trainer's options.
    o.covariance =
        fa->covariance == "diagonal" ? hmm::CovarianceKind::kDiagonal : hmm::CovarianceKind::kFull;
    o.prior_frames = fa->covariance == "shrinkage" ? fa->prior_frames : 0.0;
    o.shrinkage = fa->covariance == "shrinkage" ? fa->shrinkage : 0.0;
    o.covariance_floor = fa->covariance == "full" ? 0.0 : fa->floor;
    o.threads = fa->threads;
    auto bw = hmm::BaumWelch::Create(*data, model->dim(), o);
    if (!bw.ok()) {
      return Fail("pmon hmm fit", bw.status(), 2);
    }
    const double fit_t0 = RunSeconds();
    nlohmann::ordered_json iterations = nlohmann::ordered_json::array();
    auto summary = bw->Fit(*model, [&](const hmm::IterationReport& r) {
      if (fa->json) {
        iterations.push_back(
            {{"iteration", r.iteration}, {"loglik", r.log_likelihood}, {"ms", r.milliseconds}});
        return;
      }
      std::printf("iteration %d loglik %.17g ms %.3f\n", r.iteration, r.log_likelihood,
                  r.milliseconds);
      std::fflush(stdout);
    });
    if (!summary.ok()) {
      return Fail("pmon hmm fit", summary.status(), 1);
    }
    service::Log(service::LogLevel::kInfo, "training_done",
                 {{"iterations", summary->iterations.size()},
                  {"final_loglik", summary->final_log_likelihood},
                  {"converged", summary->converged},
                  {"seconds", RoundedSeconds(RunSeconds() - fit_t0)}});
    if (auto s = hmm::WriteModel(fa->out, *model); !s.ok()) {
      return Fail("pmon hmm fit", s, 1);
    }
    LogFileWritten("--out", fa->out);
    auto done = [&] {
      return LogDone(kExitOk, {{"iterations", summary->iterations.size()},
                               {"final_loglik", summary->final_log_likelihood},
                               {"converged", summary->converged},
                               {"kernels", hmm::KernelIsa()},
                               {"out", fa->out}});
    };
    if (fa->json) {
      nlohmann::ordered_json j;
      j["iterations"] = iterations;
      j["final_loglik"] = summary->final_log_likelihood;
      j["converged"] = summary->converged;
      j["kernels"] = hmm::KernelIsa();
      j["out"] = fa->out;
      std::cout << j.dump() << "\n";
      return done();
    }
    // stdout carries only the iteration lines (for comparison scripts); the summary goes to stderr.
    std::fprintf(stderr, "final loglik %.17g (%s), kernels %s\n", summary->final_log_likelihood,
                 summary->converged ? "converged" : "iteration limit", hmm::KernelIsa());
    return done();
  });

  auto sm = std::make_shared<std::string>();
  auto sd = std::make_shared<std::string>();
  auto st = std::make_shared<int>(0);
  auto sj = std::make_shared<bool>(false);
  CLI::App* score = hmm->add_subcommand("score", "Total log-likelihood of sequences");
  score->add_option("--model", *sm, "Model (MODEL.json)")->required();
  score->add_option("--data", *sd, "Sequences (SEQS.csv)")->required();
  score->add_option("--threads", *st, "Threads (0 = all cores)")->check(CLI::Range(0, 256));
  score->add_flag("--json", *sj, "Print {\"loglik\",\"sequences\",\"dim\"}");
  OnRun(score, [sm, sd, st, sj]() {
    auto model = hmm::ReadModel(*sm);
    if (!model.ok()) {
      return Fail("pmon hmm score", model.status(), 2);
    }
    auto data = hmm::ReadSequencesCsv(*sd);
    if (!data.ok()) {
      return Fail("pmon hmm score", data.status(), 2);
    }
    if (data->dim() != model->dim()) {
      std::cerr << "pmon hmm score: data dim = " << data->dim()
                << ". Violated constraint: equal to the model's dim " << model->dim() << "\n";
      return 2;
    }
    auto compiled = hmm::CompiledHmm::Compile(*model);
    if (!compiled.ok()) {
      return Fail("pmon hmm score", compiled.status(), 2);
    }
    const double loglik = compiled->TotalLogLikelihood(*data, *st);
    if (*sj) {
      nlohmann::ordered_json j;
      j["loglik"] = loglik;
      j["sequences"] = data->size();
      j["dim"] = data->dim();
      std::cout << j.dump() << "\n";
      return 0;
    }
    std::printf("loglik %.17g\n", loglik);
    return 0;
  });

  struct SampleArgs {
    std::string model, out;
    int sequences = 0, length = 0;
    std::uint64_t seed = 1;
    bool json = false;
  };
  auto sa = std::make_shared<SampleArgs>();
  CLI::App* sample = hmm->add_subcommand("sample", "Draw sequences from a model");
  sample->add_option("--model", sa->model, "Model (MODEL.json)")->required();
  sample->add_option("--sequences", sa->sequences, "Number of sequences")
      ->required()
      ->check(CLI::PositiveNumber);
  sample->add_option("--length", sa->length, "Frames per sequence")
      ->required()
      ->check(CLI::PositiveNumber);
  sample->add_option("--seed", sa->seed, "Random seed")->required()->check(SeedValidator());
  sample->add_option("--out", sa->out, "Sequences (SEQS.csv)")->required();
  sample->add_flag("--json", sa->json, "Print {\"sequences\",\"length\",\"seed\",\"out\"}");
  OnRun(sample, [sa]() {
    if (auto s = CheckOutputFile("--out", sa->out); !s.ok()) return Fail("pmon hmm sample", s, 2);
    auto model = hmm::ReadModel(sa->model);
    if (!model.ok()) {
      return Fail("pmon hmm sample", model.status(), 2);
    }
    if (auto c = hmm::CompiledHmm::Compile(*model); !c.ok()) {
      return Fail("pmon hmm sample", c.status(), 2);
    }
    const hmm::SequenceSet data = hmm::Sample(*model, sa->sequences, sa->length, sa->seed);
    if (auto s = hmm::WriteSequencesCsv(sa->out, data); !s.ok()) {
      return Fail("pmon hmm sample", s, 1);
    }
    if (sa->json) {
      nlohmann::ordered_json j;
      j["sequences"] = sa->sequences;
      j["length"] = sa->length;
      j["seed"] = sa->seed;
      j["out"] = sa->out;
      std::cout << j.dump() << "\n";
    }
    return 0;
  });

  auto aa = std::make_shared<AnytimeArgs>();
  CLI::App* anytime = hmm->add_subcommand(
      "anytime", "Accuracy of the hmm plugin from the first t of T feature frames, t = 1 … T");
  anytime->add_option("--train", aa->train, "Training dataset (.pmds)")->required();
  anytime->add_option("--test", aa->test, "Test dataset (.pmds, other seeds)")->required();
  anytime->add_option("--task", aa->task, "Task file")->capture_default_str();
  anytime->add_option("--config", aa->config,
                      "Evaluation configuration, a file or a shipped name (sim_default, paper): "
                      "features, pretrigger, hmm configuration; default: eval's built-in defaults");
  anytime->add_option("--plugin-dir", aa->plugin_dirs,
                      "Plugin directory (repeatable; default PMON_PLUGIN_DIR, else "
                      "<prefix>/lib/pmon/plugins installed or <build>/plugins)");
  anytime->add_flag("--json", aa->json, "One JSON object instead of the table");
  OnRun(anytime, [aa]() { return RunAnytime(*aa); });
}

PMON_REGISTER_COMMANDS(AddHmmCommands, 30)

}  // namespace pmon::cli
