// Import speed of recorded logs (pmon::logs, `pmon log import`): one hour of a 200 Hz 6-axis F/T
// log as whitespace-separated text (t fx fy fz tx ty tz, 9 decimals of time, values as a logger
// writes them), a labels file of 120 phases, imported into a dataset in memory and then written
// as .pmds. Prints the wall and CPU time of ImportManifest and of the write; target (issue 14):
// ≤ 2 s for the import.
//
//   build/bin/logs_bench [--minutes 60] [--rate 200] [--dir /tmp/pmon_logs_bench]
#include <chrono>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>

#include "pmon/framework/dataset.h"
#include "pmon/logs/log_import.h"

namespace {

double CpuSeconds() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return t.tv_sec + 1e-9 * t.tv_nsec;
}

}  // namespace

int main(int argc, char** argv) {
  double minutes = 60, rate = 200;
  std::filesystem::path dir = std::filesystem::temp_directory_path() / "pmon_logs_bench";
  for (int i = 1; i + 1 < argc; i += 2) {
    if (!std::strcmp(argv[i], "--minutes")) minutes = std::atof(argv[i + 1]);
    if (!std::strcmp(argv[i], "--rate")) rate = std::atof(argv[i + 1]);
    if (!std::strcmp(argv[i], "--dir")) dir = argv[i + 1];
  }
  std::filesystem::create_directories(dir);
  const long n = static_cast<long>(minutes * 60 * rate);
  {
    std::mt19937_64 rng(1);
    std::normal_distribution<double> g(0.0, 1.0);
    std::ofstream log(dir / "run.txt");
    char line[256];
    const std::int64_t period = static_cast<std::int64_t>(1e9 / rate);
    for (long i = 0; i < n; ++i) {
      const std::int64_t t = i * period;
      std::snprintf(line, sizeof line, "%lld.%09lld %.4f %.4f %.4f %.5f %.5f %.5f\n",
                    static_cast<long long>(t / 1'000'000'000),
                    static_cast<long long>(t % 1'000'000'000), 10 + g(rng), -3 + g(rng),
                    25 + g(rng), 0.1 * g(rng), 0.1 * g(rng), 0.05 * g(rng));
      log << line;
    }
    std::ofstream labels(dir / "run.labels.csv");
    labels << "time,state\n";
    const int phases = 120;
    for (int k = 0; k < phases; ++k) {
      labels << (k * minutes * 60 / phases + 0.5) << ",s" << (k % 4) << "\n";
    }
    std::ofstream(dir / "manifest.csv") << "trial,log,labels\nrun,run.txt,run.labels.csv\n";
  }
  const auto bytes = std::filesystem::file_size(dir / "run.txt");
  pmon::logs::ImportOptions o;
  o.log.columns = *pmon::logs::ParseColumnList("t,fx,fy,fz,tx,ty,tz");
  o.any_source = true;
  const auto w0 = std::chrono::steady_clock::now();
  const double c0 = CpuSeconds();
  auto r = pmon::logs::ImportManifest(dir / "manifest.csv", o);
  const double import_wall =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - w0).count();
  const double import_cpu = CpuSeconds() - c0;
  if (!r.ok()) {
    std::fprintf(stderr, "logs_bench: %s\n", std::string(r.status().message()).c_str());
    return 1;
  }
  const auto w1 = std::chrono::steady_clock::now();
  const auto st = pmon::WriteDataset(dir / "run.pmds", r->dataset);
  const double write_wall =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - w1).count();
  if (!st.ok()) {
    std::fprintf(stderr, "logs_bench: %s\n", std::string(st.message()).c_str());
    return 1;
  }
  std::printf("log: %ld samples (%.0f min at %.0f Hz, 6 axes), %.1f MB of text\n", n, minutes, rate,
              bytes / 1e6);
  std::printf("import: %.3f s wall, %.3f s CPU (%.1f M samples/s); %zu examples, %zu records\n",
              import_wall, import_cpu, n / import_wall / 1e6, r->dataset.examples.size(),
              r->dataset.records.size());
  std::printf("write .pmds: %.3f s wall; target: import <= 2 s -> %s\n", write_wall,
              import_wall <= 2.0 ? "met" : "NOT met");
  std::filesystem::remove_all(dir);
  return 0;
}
