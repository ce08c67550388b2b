#include <algorithm>
#include <cstdio>
#include <sstream>

#include "pmon/eval/metrics.h"
#include "soak_parts.h"

// The soak's judge: the checks from the tallies (bench/soak.cc "the rules"), the table and the
// JSON. The actors are in soak_parts.cc.
namespace pmon::soak {
namespace {
double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : eval::PercentileOfSorted(v, 0.5);
}

std::string Fmt(const char* f, double a, double b = 0, double c = 0) {
  char buf[256];
  std::snprintf(buf, sizeof buf, f, a, b, c);
  return buf;
}

std::string JsonString(const std::string& s) {
  std::string o = "\"";
  for (char ch : s) {
    if (ch == '"' || ch == '\\') {
      o += '\\';
      o += ch;
    } else if (static_cast<unsigned char>(ch) < 0x20) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\u%04x",
                    static_cast<unsigned>(static_cast<unsigned char>(ch)));
      o += buf;
    } else {
      o += ch;
    }
  }
  return o + "\"";
}

// The flatness rule on one series (bench/soak.cc "flat").
Check Flat(const std::string& name, const std::vector<ResourceSample>& samples,
           double (*value)(const ResourceSample&), double tolerance, double slack,
           const char* unit) {
  const double total = samples.empty() ? 0 : samples.back().t_s;
  const double warmup = std::max(10.0, 0.1 * total);
  std::vector<double> post;
  for (const auto& s : samples) {
    if (s.t_s >= warmup) post.push_back(value(s));
  }
  Check c{name, "", "", true};
  c.rule = Fmt("median of the last third <= median of the first third x %.2f + %g", 1 + tolerance,
               slack) +
           unit + Fmt(" (after %.0f s of warm-up; judged with >= 60 s after it)", warmup);
  const std::size_t third = post.size() / 3;
  if (third == 0) {
    c.measured = "too few samples";
    c.judged = false;
    return c;
  }
  const double first = Median({post.begin(), post.begin() + third});
  const double last = Median({post.end() - third, post.end()});
  const double peak = *std::max_element(post.begin(), post.end());
  c.measured = Fmt("first third %.1f, last third %.1f, peak %.1f", first, last, peak) + unit;
  c.judged = total - warmup >= 60;
  c.pass = !c.judged || last <= first * (1 + tolerance) + slack;
  return c;
}

}  // namespace

std::string LatencyBreakdown(Results& r) {
  std::lock_guard<std::mutex> l(r.mu);
  const StreamTotals& t = r.streams;
  constexpr std::int64_t kAfterNs = 50'000'000;  // what an actor leaves behind (queues, caches)
  auto overlaps = [&](const std::vector<Interval>& spans, std::int64_t a, std::int64_t b) {
    for (const Interval& i : spans) {
      if (a <= i.end_ns + kAfterNs && i.start_ns <= b) return true;
    }
    return false;
  };
  std::vector<double> groups[4];
  for (std::size_t i = 0; i < t.latencies_ns.size(); ++i) {
    const std::int64_t b = t.received_ns[i], a = b - t.latencies_ns[i];
    const int g = overlaps(r.fault_spans, a, b)   ? 0
                  : overlaps(r.abuse_spans, a, b) ? 1
                  : overlaps(r.model_spans, a, b) ? 2
                                                  : 3;
    groups[g].push_back(t.latencies_ns[i] * 1e-6);
  }
  static const char* kNames[] = {"during a fault", "during a huge/malformed stream",
                                 "during Train/PutModel", "none of them"};
  std::string out = "latency p99 by what else was happening:";
  for (int g = 0; g < 4; ++g) {
    std::sort(groups[g].begin(), groups[g].end());
    out += std::string(g ? ";" : "") + " " + kNames[g] + " " +
           (groups[g].empty() ? std::string("-")
                              : Fmt("%.3f ms", eval::PercentileOfSorted(groups[g], 0.99))) +
           " (" + std::to_string(groups[g].size()) + ")";
  }
  return out;
}

std::vector<Check> Judge(Results& r, const Options& o) {
  const std::string breakdown = LatencyBreakdown(r);
  std::lock_guard<std::mutex> l(r.mu);
  std::vector<Check> out;
  StreamTotals& t = r.streams;
  const std::uint64_t unexcused = t.Unexcused();
  {
    std::lock_guard<std::mutex> lt(t.mu);
    Check c{"one verdict per event", "", "", true};
    c.measured = std::to_string(t.streams) + " streams (" + std::to_string(t.failed) +
                 " not OK), " + std::to_string(t.events) + " events, " +
                 std::to_string(t.verdicts) + " verdicts, " + std::to_string(t.duplicates) +
                 " duplicate, " + std::to_string(t.orphans) + " without event, " +
                 std::to_string(t.unanswered) + " unanswered (" + std::to_string(unexcused) +
                 " with a complete window)";
    c.rule =
        "every event exactly one verdict; none without its event; an event unanswered only "
        "when its window passed the stream's last sample; every stream ends OK";
    c.pass =
        t.verdicts > 0 && t.failed == 0 && t.duplicates == 0 && t.orphans == 0 && unexcused == 0;
    out.push_back(c);
    std::sort(t.latencies_ns.begin(), t.latencies_ns.end());
    std::vector<double> ms(t.latencies_ns.begin(), t.latencies_ns.end());
    for (double& v : ms) v *= 1e-6;
    Check lat{"latency p99", "", Fmt("p99 < %g ms", o.p99_ms), true};
    const double p99 = ms.empty() ? 0 : eval::PercentileOfSorted(ms, 0.99);
    lat.measured = ms.empty() ? "no verdicts"
                              : Fmt("p50 %.3f ms, p99 %.3f ms, max %.1f ms",
                                    eval::PercentileOfSorted(ms, 0.5), p99, ms.back()) +
                                    " over " + std::to_string(ms.size()) + " verdicts";
    lat.measured += "; " + breakdown;
    lat.judged = !o.no_latency_target;
    lat.pass = !lat.judged || (!ms.empty() && p99 < o.p99_ms);
    out.push_back(lat);
  }
  out.push_back(Flat(
      "RSS flat", r.samples, [](const ResourceSample& s) { return s.rss_mib; }, o.flat_tolerance, 4,
      " MiB"));
  out.push_back(Flat(
      "threads flat", r.samples,
      [](const ResourceSample& s) { return static_cast<double>(s.threads); }, o.flat_tolerance, 2,
      ""));
  out.push_back(Flat(
      "child processes flat", r.samples,
      [](const ResourceSample& s) { return static_cast<double>(s.children); }, 0, 1, ""));
  auto count = [](const auto& v, auto pred) {
    return static_cast<int>(std::count_if(v.begin(), v.end(), pred));
  };
  {
    const int huge = count(r.abuse, [](const AbuseRecord& a) { return a.kind == "huge batch"; });
    const int bad = static_cast<int>(r.abuse.size()) - huge;
    const int huge_ok =
        count(r.abuse, [](const AbuseRecord& a) { return a.kind == "huge batch" && a.ok; });
    const int bad_ok =
        count(r.abuse, [](const AbuseRecord& a) { return a.kind != "huge batch" && a.ok; });
    std::size_t bytes = 0;
    for (const auto& a : r.abuse) {
      if (a.kind == "huge batch") bytes = std::max(bytes, a.bytes);
    }
    Check h{"huge batches",
            std::to_string(huge_ok) + " of " + std::to_string(huge) + " OK (" +
                std::to_string(bytes) + " bytes each)",
            "each stream ends OK", huge_ok == huge, huge > 0};
    Check m{"malformed requests",
            std::to_string(bad_ok) + " of " + std::to_string(bad) + " got their code and message",
            "each ends its stream with the documented code (docs/bad-input.md)", bad_ok == bad,
            bad > 0};
    out.push_back(h);
    out.push_back(m);
  }
  {
    const int n = static_cast<int>(r.faults.size());
    const int answered = count(r.faults, [](const FaultRecord& f) { return f.answered; });
    double worst = 0;
    bool all_back = true;
    for (const auto& f : r.faults) {
      worst = std::max(worst, f.back_ms);
      all_back = all_back && f.back_ms >= 0 && f.back_ms < 1e3 * o.back_within_s;
    }
    out.push_back(
        {"faults answered by the others",
         std::to_string(answered) + " of " + std::to_string(n) + " (segv and hang alternately)",
         "the poisoned Recognize answers OK; the faulted plugin unavailable / "
         "deadline_exceeded, centroid ok",
         answered == n, n > 0});
    out.push_back({"faulted plugin back", Fmt("slowest %.0f ms", worst),
                   Fmt("each faulted plugin answers ok again within %g s", o.back_within_s),
                   all_back, n > 0});
  }
  {
    const int n = static_cast<int>(r.model_calls.size());
    const int ok = count(r.model_calls, [](const ModelCall& m) { return m.ok; });
    double worst = 0;
    for (const auto& m : r.model_calls) worst = std::max(worst, m.ms);
    out.push_back(
        {"Train and PutModel",
         std::to_string(ok) + " of " + std::to_string(n) + " OK, slowest " + Fmt("%.0f ms", worst),
         "each succeeds", ok == n, n > 0});
  }
  out.push_back({"server alive", r.server_end, "running at the end", r.server_alive});
  return out;
}

void PrintReport(Results& r, const std::vector<Check>& checks, std::FILE* out) {
  std::lock_guard<std::mutex> l(r.mu);
  std::fprintf(
      out,
      "soak: %.0f s; pacer lag max %.1f ms; server-side p99 %.1f us; verdicts with a "
      "monitor not ok %llu, verdicts with no fused event (error set) %llu, late batches %llu\n",
      r.seconds, r.pacer_lag_ms, r.server_p99_us,
      static_cast<unsigned long long>(r.streams.degraded),
      static_cast<unsigned long long>(r.streams.error_verdicts),
      static_cast<unsigned long long>(r.streams.late));
  for (const auto& p : r.plugins) std::fprintf(out, "  plugin %s\n", p.c_str());
  for (const auto& f : r.streams.failures) std::fprintf(out, "  stream not OK: %s\n", f.c_str());
  for (const auto& f : r.faults) {
    if (!f.detail.empty()) std::fprintf(out, "  fault %s: %s\n", f.kind.c_str(), f.detail.c_str());
  }
  for (const auto& a : r.abuse) {
    if (!a.ok) {
      std::fprintf(out, "  %s: expected %s, got %s\n", a.kind.c_str(), a.expected.c_str(),
                   a.got.c_str());
    }
  }
  for (const auto& m : r.model_calls) {
    if (!m.ok) std::fprintf(out, "  %s: %s\n", m.what.c_str(), m.error.c_str());
  }
  std::fprintf(out, "%-30s %-6s %s\n", "check", "result", "measured  [rule]");
  for (const Check& c : checks) {
    std::fprintf(out, "%-30s %-6s %s  [%s]\n", c.name.c_str(),
                 !c.judged ? "report"
                 : c.pass  ? "pass"
                           : "FAIL",
                 c.measured.c_str(), c.rule.c_str());
  }
}

std::string ToJson(Results& r, const Options& o, const std::vector<Check>& checks) {
  std::lock_guard<std::mutex> l(r.mu);
  std::ostringstream j;
  j << "{\"seconds\":" << r.seconds << ",\"streams\":" << o.streams
    << ",\"tls\":" << (o.tls ? "true" : "false") << ",\"checks\":[";
  for (std::size_t i = 0; i < checks.size(); ++i) {
    const Check& c = checks[i];
    j << (i ? "," : "") << "{\"name\":" << JsonString(c.name)
      << ",\"pass\":" << (c.pass ? "true" : "false")
      << ",\"judged\":" << (c.judged ? "true" : "false")
      << ",\"measured\":" << JsonString(c.measured) << ",\"rule\":" << JsonString(c.rule) << "}";
  }
  const StreamTotals& t = r.streams;
  j << "],\"normal_streams\":{\"ended\":" << t.streams << ",\"failed\":" << t.failed
    << ",\"events\":" << t.events << ",\"verdicts\":" << t.verdicts
    << ",\"duplicates\":" << t.duplicates << ",\"orphans\":" << t.orphans
    << ",\"unanswered\":" << t.unanswered << ",\"degraded\":" << t.degraded
    << ",\"late_batches\":" << t.late << "},\"faults\":[";
  for (std::size_t i = 0; i < r.faults.size(); ++i) {
    j << (i ? "," : "") << "{\"kind\":" << JsonString(r.faults[i].kind)
      << ",\"answered\":" << (r.faults[i].answered ? "true" : "false")
      << ",\"back_ms\":" << r.faults[i].back_ms << "}";
  }
  j << "],\"model_calls\":[";
  for (std::size_t i = 0; i < r.model_calls.size(); ++i) {
    j << (i ? "," : "") << "{\"what\":" << JsonString(r.model_calls[i].what)
      << ",\"ok\":" << (r.model_calls[i].ok ? "true" : "false") << ",\"ms\":" << r.model_calls[i].ms
      << "}";
  }
  j << "],\"abuse\":[";
  for (std::size_t i = 0; i < r.abuse.size(); ++i) {
    const AbuseRecord& a = r.abuse[i];
    j << (i ? "," : "") << "{\"kind\":" << JsonString(a.kind)
      << ",\"ok\":" << (a.ok ? "true" : "false") << ",\"bytes\":" << a.bytes << ",\"ms\":" << a.ms
      << ",\"got\":" << JsonString(a.got) << "}";
  }
  j << "],\"plugins\":[";
  for (std::size_t i = 0; i < r.plugins.size(); ++i)
    j << (i ? "," : "") << JsonString(r.plugins[i]);
  j << "],\"samples\":[";
  for (std::size_t i = 0; i < r.samples.size(); ++i) {
    const ResourceSample& s = r.samples[i];
    j << (i ? "," : "") << "[" << s.t_s << "," << s.rss_mib << "," << s.threads << "," << s.children
      << "," << s.streams << "]";
  }
  j << "]}";
  return j.str();
}

}  // namespace pmon::soak
