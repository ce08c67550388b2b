// The calibrated fusion model in one file (≈ 800 lines, over the project's ~600): calibration tables,
// the backward-induction solver over the posterior grid, the policies run on line and the model's
// JSON form all share the private grid helpers below (Compositions, GridKey, Snap, SmallBuffer);
// splitting them would put those helpers in a header for one user. The JSON reader/writer is the
// part that could move out first.
#include "pmon/framework/fusion.h"

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>
#include <numeric>

#include "pmon/framework/options.h"
#include "pmon/framework/pipeline.h"
#include "pmon/framework/status.h"
#include "pmon/v1/config.pb.h"

namespace pmon {
namespace {

using Json = nlohmann::json;
constexpr double kInf = std::numeric_limits<double>::infinity();
// Two action costs closer than this (µs) are a tie; ties go to stopping, then to the lower monitor
// index, so the policy is deterministic across platforms' rounding.
constexpr double kCostTieUs = 1e-9;
// A stored probability table must sum to 1 within this (JSON round-trips doubles to 17 digits;
// the slack covers a hand-edited file's rounding).
constexpr double kTableSumTolerance = 1e-6;

void Normalise(std::span<double> lp) {
  const double z = LogSumExp(lp);
  for (double& v : lp) v = std::isfinite(z) ? v - z : -std::log(static_cast<double>(lp.size()));
}

int Argmax(std::span<const double> v) {
  int best = -1;
  for (int i = 0; i < static_cast<int>(v.size()); ++i) {
    if (v[i] == -kInf) continue;
    if (best < 0 || v[i] > v[best]) best = i;
  }
  return best;
}

// Compositions of g into k parts, in lexicographic order, appended flat to out.
void Compositions(int k, int g, std::vector<int>& cur, std::vector<int>& out) {
  if (static_cast<int>(cur.size()) == k - 1) {
    out.insert(out.end(), cur.begin(), cur.end());
    out.push_back(g);
    return;
  }
  for (int n = 0; n <= g; ++n) {
    cur.push_back(n);
    Compositions(k, g - n, cur, out);
    cur.pop_back();
  }
}

// C(g + k − 1, k − 1), saturating at limit + 1.
std::int64_t GridSize(int k, int g, std::int64_t limit) {
  std::int64_t c = 1;
  for (int i = 1; i < k; ++i) {
    c = c * (g + i) / i;
    if (c > limit) return limit + 1;
  }
  return c;
}

std::uint64_t GridKey(std::span<const int> n, int g) {
  std::uint64_t key = 0;
  for (int i = static_cast<int>(n.size()) - 1; i >= 0; --i) key = key * (g + 1) + n[i];
  return key;
}

// Per-call buffers of K values that live on the stack up to kInlineEvents admissible events (so
// Decide does not allocate) and on the heap beyond.
constexpr int kInlineEvents = 16;
template <typename T>
class SmallBuffer {
 public:
  explicit SmallBuffer(int n, T fill = T()) : n_(n) {
    if (n > kInlineEvents) heap_.assign(n, fill);
    std::fill(data(), data() + n, fill);
  }
  T* data() { return n_ > kInlineEvents ? heap_.data() : inline_.data(); }
  std::span<T> span() { return {data(), static_cast<std::size_t>(n_)}; }
  T& operator[](int i) { return data()[i]; }

 private:
  int n_;
  std::array<T, kInlineEvents> inline_{};
  std::vector<T> heap_;
};

// Largest-remainder rounding of g·p onto the grid (Σ n = g). `n` and `rem` have p.size() entries;
// no allocation (an insertion sort: K is a handful, and it is stable as the ties need).
void Snap(std::span<const double> p, int g, std::span<int> n,
          std::span<std::pair<double, int>> rem) {
  const int k = static_cast<int>(p.size());
  int total = 0;
  for (int i = 0; i < k; ++i) {
    const double x = std::clamp(p[i], 0.0, 1.0) * g;
    n[i] = static_cast<int>(std::floor(x));
    total += n[i];
    rem[i] = {x - n[i], i};
  }
  for (int i = 1; i < k; ++i) {  // descending by remainder, stable
    const auto v = rem[i];
    int j = i;
    for (; j > 0 && rem[j - 1].first < v.first; --j) rem[j] = rem[j - 1];
    rem[j] = v;
  }
  for (int j = 0; total < g; ++j, ++total) ++n[rem[j % k].second];
  for (int j = 0; total > g; ++j) {  // only when p does not sum to 1 (rounding)
    int& v = n[rem[k - 1 - (j % k)].second];
    if (v > 0) --v, --total;
  }
}

void Snap(std::span<const double> p, int g, std::vector<int>& n) {
  n.assign(p.size(), 0);
  std::vector<std::pair<double, int>> rem(p.size());
  Snap(p, g, n, rem);
}

bool AllowedKind(std::string_view s, PolicyKind* k) {
  static const std::pair<const char*, PolicyKind> kNames[] = {
      {"product", PolicyKind::kProduct},
      {"calibrated_product", PolicyKind::kCalibratedProduct},
      {"majority", PolicyKind::kMajority},
      {"highest_confidence", PolicyKind::kHighestConfidence},
      {"fixed_order", PolicyKind::kFixedOrder},
      {"controller", PolicyKind::kController}};
  for (const auto& [n, kind] : kNames) {
    if (s == n) {
      *k = kind;
      return true;
    }
  }
  return false;
}

}  // namespace

int OutputSymbol(const MonitorAnswer& a, int k, int bins) {
  if (!a.ok() || a.best >= k) return 0;
  int bin = 0;
  if (k > 1 && bins > 1) {
    const double lo = 1.0 / k;
    const double u = (a.confidence - lo) / (1.0 - lo);
    bin = std::clamp(static_cast<int>(std::floor(u * bins)), 0, bins - 1);
  }
  return 1 + a.best * bins + bin;
}

std::string Policy::Name(std::span<const std::string> monitors) const {
  switch (kind) {
    case PolicyKind::kSingle:
      return monitor >= 0 && monitor < static_cast<int>(monitors.size()) ? monitors[monitor]
                                                                         : "single?";
    case PolicyKind::kProduct:
      return "product";
    case PolicyKind::kCalibratedProduct:
      return "calibrated_product";
    case PolicyKind::kMajority:
      return "majority";
    case PolicyKind::kHighestConfidence:
      return "highest_confidence";
    case PolicyKind::kFixedOrder:
      return "fixed_order";
    case PolicyKind::kController:
      return "controller";
  }
  return "?";
}

absl::StatusOr<FusionModel> FusionModel::Calibrate(const TaskModel& task,
                                                   std::vector<std::string> monitors,
                                                   std::vector<double> cost_us,
                                                   std::span<const CalibrationExample> examples,
                                                   const FusionOptions& options) {
  const int m = static_cast<int>(monitors.size());
  if (m < 1 || m > kMaxFusionMonitors)
    return InvalidField("monitors.size", m, "1 <= monitors <= 8");
  if (static_cast<int>(cost_us.size()) != m)
    return InvalidField("cost_us.size", cost_us.size(), "one cost per monitor");
  for (int i = 0; i < m; ++i) {
    if (!(std::isfinite(cost_us[i]) && cost_us[i] >= 0))
      return InvalidField("cost_us[" + monitors[i] + "]", cost_us[i], "finite and >= 0");
  }
  PMON_RETURN_IF_ERROR(ValidateFusionOptions(options, ""));
  {
    std::vector<int> seen(m, 0);
    for (int o : options.order) {
      if (o < 0 || o >= m || seen[o]++) return InvalidField("order", o, "distinct monitor indices");
    }
  }

  FusionModel f;
  f.monitors_ = std::move(monitors);
  f.cost_us_ = std::move(cost_us);
  f.options_ = options;
  f.states_.resize(task.num_states());
  const int b = options.confidence_bins;
  for (int s = 0; s < task.num_states(); ++s) {
    StateModel& st = f.states_[s];
    const auto adm = task.Admissible(s);
    st.k = static_cast<int>(adm.size());
    for (int e : adm) st.events.push_back(task.event(e).name());
    if (st.k == 0) continue;
    st.log_prior.assign(st.k, -std::log(static_cast<double>(st.k)));
    const int sym = f.Symbols(st);
    st.counts.assign(m, std::vector<int>(static_cast<std::size_t>(st.k) * sym, 0));
    if (st.k > 1 && GridSize(st.k, options.posterior_grid, kMaxGridPoints) > kMaxGridPoints) {
      return InvalidField("posterior_grid", options.posterior_grid,
                          "C(G+K-1, K-1) <= 200000 grid points for state " + task.state(s).name() +
                              " with K = " + std::to_string(st.k));
    }
  }
  for (std::size_t i = 0; i < examples.size(); ++i) {
    const auto& ex = examples[i];
    const std::string where = "examples[" + std::to_string(i) + "]";
    if (ex.state < 0 || ex.state >= task.num_states())
      return InvalidField(where + ".state", ex.state, "a state of the task");
    StateModel& st = f.states_[ex.state];
    if (ex.truth < 0 || ex.truth >= st.k)
      return InvalidField(where + ".truth", ex.truth, "an index into the state's admissible set");
    if (static_cast<int>(ex.answers.size()) != m)
      return InvalidField(where + ".answers.size", ex.answers.size(), "one answer per monitor");
    for (int j = 0; j < m; ++j) {
      const auto& a = ex.answers[j];
      if (a.ok() && (a.best < 0 || a.best >= st.k))
        return InvalidField(where + ".answers[" + f.monitors_[j] + "].best", a.best,
                            "an index into the state's admissible set");
      ++st.counts[j][static_cast<std::size_t>(ex.truth) * f.Symbols(st) + OutputSymbol(a, st.k, b)];
    }
    st.calibrated = true;
  }
  for (auto& st : f.states_) {
    if (st.k == 0) continue;
    const int sym = f.Symbols(st);
    st.log_lik.assign(m, std::vector<double>(st.counts.empty() ? 0 : st.counts[0].size()));
    for (int j = 0; j < m; ++j) {
      for (int e = 0; e < st.k; ++e) {
        double n = 0;
        for (int o = 0; o < sym; ++o) n += st.counts[j][e * sym + o];
        const double den = std::log(n + options.laplace * sym);
        for (int o = 0; o < sym; ++o)
          st.log_lik[j][e * sym + o] = std::log(st.counts[j][e * sym + o] + options.laplace) - den;
      }
    }
  }
  f.CacheFixedOrder();
  PMON_RETURN_IF_ERROR(f.SolvePolicy(options.lambda_us));
  return f;
}

absl::Status FusionModel::SolvePolicy(double lambda_us) {
  if (!(lambda_us > 0 && std::isfinite(lambda_us)))
    return InvalidField("lambda_us", lambda_us, "> 0");
  options_.lambda_us = lambda_us;
  for (auto& st : states_) Solve(st);
  return absl::OkStatus();
}

void FusionModel::Solve(StateModel& st) const {
  st.grid.clear();
  st.action.clear();
  st.value0.clear();
  st.grid_index.clear();
  if (st.k < 2) return;
  const int g = options_.posterior_grid;
  std::vector<int> cur;
  Compositions(st.k, g, cur, st.grid);
  const int points = static_cast<int>(st.grid.size()) / st.k;
  for (int p = 0; p < points; ++p)
    st.grid_index[GridKey({st.grid.data() + p * st.k, static_cast<std::size_t>(st.k)}, g)] = p;

  const int m = static_cast<int>(monitors_.size());
  const int sym = Symbols(st);
  // Transitions: for monitor j at point p, symbol o: predictive probability and next point.
  std::vector<std::vector<double>> pred(m, std::vector<double>(points * sym));
  std::vector<std::vector<int>> next(m, std::vector<int>(points * sym));
  std::vector<double> prob(st.k), post(st.k);
  std::vector<int> n;
  for (int j = 0; j < m; ++j) {
    for (int p = 0; p < points; ++p) {
      for (int e = 0; e < st.k; ++e) prob[e] = static_cast<double>(st.grid[p * st.k + e]) / g;
      for (int o = 0; o < sym; ++o) {
        double z = 0;
        for (int e = 0; e < st.k; ++e) {
          post[e] = prob[e] * std::exp(st.log_lik[j][e * sym + o]);
          z += post[e];
        }
        pred[j][p * sym + o] = z;
        if (z > 0) {
          for (double& v : post) v /= z;
        } else {
          post = prob;
        }
        Snap(post, g, n);
        next[j][p * sym + o] = st.grid_index.at(GridKey(n, g));
      }
    }
  }
  const std::uint32_t full = (1u << m) - 1;
  std::vector<std::vector<double>> value(full + 1, std::vector<double>(points));
  st.action.assign(full + 1, std::vector<int>(points, -1));
  // Every superset of `mask` is numerically larger, so descending order is backward induction.
  for (std::int64_t mask = full; mask >= 0; --mask) {
    for (int p = 0; p < points; ++p) {
      int top = 0;
      for (int e = 0; e < st.k; ++e) top = std::max(top, st.grid[p * st.k + e]);
      double best = options_.lambda_us * (1.0 - static_cast<double>(top) / g);
      int act = -1;
      for (int j = 0; j < m; ++j) {
        if (mask & (1u << j)) continue;
        const auto& vn = value[mask | (1u << j)];
        double q = cost_us_[j];
        for (int o = 0; o < sym; ++o) q += pred[j][p * sym + o] * vn[next[j][p * sym + o]];
        if (q < best - kCostTieUs) {
          best = q;
          act = j;
        }
      }
      value[mask][p] = best;
      st.action[mask][p] = act;
    }
  }
  st.value0 = value[0];
}

double FusionModel::LogLikelihood(int state, int monitor, int event, int symbol) const {
  const StateModel& st = states_.at(state);
  return st.log_lik.at(monitor).at(static_cast<std::size_t>(event) * Symbols(st) + symbol);
}

void FusionModel::LogPosterior(int state, std::uint32_t ran, std::span<const MonitorAnswer> answers,
                               std::span<double> log_posterior) const {
  const MonitorAnswer* ptr[kMaxFusionMonitors] = {};
  const int m = std::min<int>(monitors_.size(), kMaxFusionMonitors);
  for (int j = 0; j < m && j < static_cast<int>(answers.size()); ++j) ptr[j] = &answers[j];
  LogPosteriorOf(state, ran, ptr, log_posterior);
}

void FusionModel::LogPosteriorOf(int state, std::uint32_t ran, const MonitorAnswer* const* answers,
                                 std::span<double> log_posterior) const {
  const StateModel& st = states_.at(state);
  const int sym = Symbols(st);
  for (int e = 0; e < st.k; ++e) log_posterior[e] = st.log_prior[e];
  for (int j = 0; j < static_cast<int>(monitors_.size()); ++j) {
    if (!(ran & (1u << j)) || answers[j] == nullptr) continue;
    // A monitor out of reach (its process down, docs/isolation.md) did not run: no evidence, not
    // the "no answer" symbol it was calibrated with.
    if (Unreachable(answers[j]->code)) continue;
    const int o = OutputSymbol(*answers[j], st.k, options_.confidence_bins);
    for (int e = 0; e < st.k; ++e) log_posterior[e] += st.log_lik[j][e * sym + o];
  }
  Normalise(log_posterior.subspan(0, st.k));
}

int FusionModel::GridIndex(const StateModel& st, std::span<const double> log_posterior) const {
  SmallBuffer<double> p(st.k);
  SmallBuffer<int> n(st.k);
  SmallBuffer<std::pair<double, int>> rem(st.k);
  for (int e = 0; e < st.k; ++e) p[e] = std::exp(log_posterior[e]);
  Snap(p.span(), options_.posterior_grid, n.span(), rem.span());
  return st.grid_index.at(GridKey(n.span(), options_.posterior_grid));
}

int FusionModel::NextMonitor(int state, std::uint32_t ran,
                             std::span<const double> log_posterior) const {
  const StateModel& st = states_.at(state);
  if (st.k < 2 || st.action.empty() || ran >= st.action.size()) return -1;
  return st.action[ran][GridIndex(st, log_posterior)];
}

double FusionModel::ExpectedCost(int state) const {
  const StateModel& st = states_.at(state);
  if (st.k < 2 || st.value0.empty()) return 0.0;
  return st.value0[GridIndex(st, st.log_prior)];
}

std::vector<int> FusionModel::FixedOrder() const { return fixed_order_; }

void FusionModel::CacheFixedOrder() {
  if (!options_.order.empty()) {
    fixed_order_ = options_.order;
    return;
  }
  fixed_order_.resize(monitors_.size());
  std::iota(fixed_order_.begin(), fixed_order_.end(), 0);
  std::stable_sort(fixed_order_.begin(), fixed_order_.end(),
                   [&](int a, int b) { return cost_us_[a] < cost_us_[b]; });
}

std::vector<Policy> FusionModel::Policies() const {
  std::vector<Policy> p;
  for (int j = 0; j < static_cast<int>(monitors_.size()); ++j)
    p.push_back({PolicyKind::kSingle, j});
  for (PolicyKind k :
       {PolicyKind::kProduct, PolicyKind::kCalibratedProduct, PolicyKind::kMajority,
        PolicyKind::kHighestConfidence, PolicyKind::kFixedOrder, PolicyKind::kController})
    p.push_back({k, -1});
  return p;
}

Decision FusionModel::Decide(const Policy& policy, int state,
                             const std::function<const MonitorAnswer&(int)>& run) const {
  Decision d;
  if (state < 0 || state >= num_states()) return d;
  const StateModel& st = states_[state];
  if (st.k == 0) return d;
  if (st.k == 1) {  // nothing to decide: no monitor runs
    d.best = 0;
    d.confidence = 1.0;
    return d;
  }
  const int m = static_cast<int>(monitors_.size());
  // The answers as run(j) returned them (references valid until Decide returns), no copies.
  const MonitorAnswer* answers[kMaxFusionMonitors] = {};
  auto call = [&](int j) -> const MonitorAnswer& {
    if (!(d.ran & (1u << j))) {
      answers[j] = &run(j);
      d.ran |= 1u << j;
      d.compute_us += answers[j]->compute_us();
    }
    return *answers[j];
  };
  SmallBuffer<double> lp_buf(st.k);
  const std::span<double> lp = lp_buf.span();
  auto finish = [&]() {
    d.best = Argmax(lp);
    d.confidence = d.best >= 0 ? std::exp(lp[d.best]) : 0.0;
  };
  PolicyKind kind = policy.kind;
  if (!st.calibrated && (kind == PolicyKind::kCalibratedProduct ||
                         kind == PolicyKind::kFixedOrder || kind == PolicyKind::kController))
    kind = PolicyKind::kProduct;  // nothing to calibrate with: the uncalibrated rule

  switch (kind) {
    case PolicyKind::kSingle: {
      if (policy.monitor < 0 || policy.monitor >= m) return d;
      const auto& a = call(policy.monitor);
      if (a.ok()) {
        d.best = a.best;
        d.confidence = a.confidence;
      }
      return d;
    }
    case PolicyKind::kProduct: {
      ProductRule rule(lp);
      for (int j = 0; j < m; ++j) {
        const auto& a = call(j);
        if (a.ok()) rule.Add(a.log_scores);
      }
      d.best = rule.Finish(&d.confidence);
      return d;
    }
    case PolicyKind::kCalibratedProduct: {
      for (int j = 0; j < m; ++j) call(j);
      LogPosteriorOf(state, d.ran, answers, lp);
      finish();
      return d;
    }
    case PolicyKind::kMajority: {
      SmallBuffer<int> votes(st.k, 0);
      SmallBuffer<double> conf(st.k, 0.0);
      for (int j = 0; j < m; ++j) {
        const auto& a = call(j);
        if (!a.ok()) continue;
        ++votes[a.best];
        conf[a.best] += a.confidence;
      }
      int voters = 0;
      for (int e = 0; e < st.k; ++e) {
        voters += votes[e];
        if (votes[e] == 0) continue;
        if (d.best < 0 || votes[e] > votes[d.best] ||
            (votes[e] == votes[d.best] && conf[e] > conf[d.best]))
          d.best = e;
      }
      if (d.best >= 0) d.confidence = static_cast<double>(votes[d.best]) / voters;
      return d;
    }
    case PolicyKind::kHighestConfidence: {
      for (int j = 0; j < m; ++j) {
        const auto& a = call(j);
        if (a.ok() && (d.best < 0 || a.confidence > d.confidence)) {
          d.best = a.best;
          d.confidence = a.confidence;
        }
      }
      return d;
    }
    case PolicyKind::kFixedOrder: {
      for (int j : fixed_order_) {
        call(j);
        LogPosteriorOf(state, d.ran, answers, lp);
        if (std::exp(*std::max_element(lp.begin(), lp.end())) >= options_.tau) break;
      }
      finish();
      return d;
    }
    case PolicyKind::kController: {
      for (int e = 0; e < st.k; ++e) lp[e] = st.log_prior[e];
      for (int step = 0; step < m; ++step) {
        const int j = NextMonitor(state, d.ran, lp);
        if (j < 0 || (d.ran & (1u << j))) break;
        call(j);
        LogPosteriorOf(state, d.ran, answers, lp);
      }
      finish();
      return d;
    }
  }
  return d;
}

std::string FusionModel::ToJson() const {
  nlohmann::ordered_json j;
  j["format"] = kFusionFormat;
  j["version"] = kFusionVersion;
  nlohmann::ordered_json o;
  o["confidence_bins"] = options_.confidence_bins;
  o["laplace"] = options_.laplace;
  o["posterior_grid"] = options_.posterior_grid;
  o["lambda_us"] = options_.lambda_us;
  o["tau"] = options_.tau;
  o["order"] = options_.order;
  j["options"] = o;
  j["monitors"] = nlohmann::ordered_json::array();
  for (std::size_t i = 0; i < monitors_.size(); ++i)
    j["monitors"].push_back({{"name", monitors_[i]}, {"mean_compute_us", cost_us_[i]}});
  j["states"] = nlohmann::ordered_json::array();
  for (const auto& st : states_) {
    nlohmann::ordered_json s;
    s["events"] = st.events;
    s["calibrated"] = st.calibrated;
    if (st.k > 0) {
      std::vector<double> prior(st.k);
      for (int e = 0; e < st.k; ++e) prior[e] = std::exp(st.log_prior[e]);
      s["prior"] = prior;
      // likelihood[m][e][o] = P(o | e, m) and the counts behind it.
      const int sym = Symbols(st);
      nlohmann::ordered_json lik = nlohmann::ordered_json::array(),
                             cnt = nlohmann::ordered_json::array();
      for (std::size_t mi = 0; mi < monitors_.size(); ++mi) {
        nlohmann::ordered_json lm = nlohmann::ordered_json::array(),
                               cm = nlohmann::ordered_json::array();
        for (int e = 0; e < st.k; ++e) {
          std::vector<double> row(sym);
          std::vector<int> crow(sym);
          for (int q = 0; q < sym; ++q) {
            row[q] = std::exp(st.log_lik[mi][e * sym + q]);
            crow[q] = st.counts[mi][e * sym + q];
          }
          lm.push_back(row);
          cm.push_back(crow);
        }
        lik.push_back(lm);
        cnt.push_back(cm);
      }
      s["likelihood"] = lik;
      s["counts"] = cnt;
      s["policy"] = st.action;  // [mask][grid point], grid points in lexicographic order
    }
    j["states"].push_back(s);
  }
  return j.dump();
}

absl::StatusOr<FusionModel> FusionModel::FromJson(std::string_view text, const TaskModel& task) {
  Json j = Json::parse(text, nullptr, false);
  if (j.is_discarded() || !j.is_object())
    return absl::InvalidArgumentError("fusion model: not a JSON object");
  try {
    if (j.value("format", "") != kFusionFormat)
      return InvalidField("format", j.value("format", ""),
                          std::string("\"") + kFusionFormat + "\"");
    if (j.value("version", -1) != kFusionVersion)
      return InvalidField("version", j.value("version", -1), "1");
    FusionOptions opt;
    const Json& o = j.at("options");
    opt.confidence_bins = o.at("confidence_bins").get<int>();
    opt.laplace = o.at("laplace").get<double>();
    opt.posterior_grid = o.at("posterior_grid").get<int>();
    opt.lambda_us = o.at("lambda_us").get<double>();
    opt.tau = o.at("tau").get<double>();
    opt.order = o.at("order").get<std::vector<int>>();
    std::vector<std::string> names;
    std::vector<double> costs;
    for (const auto& mj : j.at("monitors")) {
      names.push_back(mj.at("name").get<std::string>());
      costs.push_back(mj.at("mean_compute_us").get<double>());
    }
    // Re-derive the structure through Calibrate (validates options and sizes), then load tables.
    PMON_ASSIGN_OR_RETURN(FusionModel f, Calibrate(task, names, costs, {}, opt));
    const Json& states = j.at("states");
    if (static_cast<int>(states.size()) != task.num_states())
      return absl::FailedPreconditionError(
          "fusion model: states.size = " + std::to_string(states.size()) + " but the task has " +
          std::to_string(task.num_states()));
    for (int s = 0; s < task.num_states(); ++s) {
      StateModel& st = f.states_[s];
      const Json& sj = states[s];
      const std::string where = "states[" + std::to_string(s) + "]";
      if (sj.at("events").get<std::vector<std::string>>() != st.events)
        return absl::FailedPreconditionError("fusion model: " + where +
                                             ".events differ from the task's admissible set");
      st.calibrated = sj.at("calibrated").get<bool>();
      if (st.k == 0) continue;
      const auto prior = sj.at("prior").get<std::vector<double>>();
      if (static_cast<int>(prior.size()) != st.k)
        return InvalidField(where + ".prior.size", prior.size(), "K");
      for (int e = 0; e < st.k; ++e) st.log_prior[e] = std::log(prior[e]);
      const int sym = f.Symbols(st);
      const auto lik = sj.at("likelihood").get<std::vector<std::vector<std::vector<double>>>>();
      const auto cnt = sj.at("counts").get<std::vector<std::vector<std::vector<int>>>>();
      if (lik.size() != names.size() || cnt.size() != names.size())
        return InvalidField(where + ".likelihood.size", lik.size(), "one table per monitor");
      for (std::size_t mi = 0; mi < names.size(); ++mi) {
        if (static_cast<int>(lik[mi].size()) != st.k || static_cast<int>(cnt[mi].size()) != st.k)
          return InvalidField(where + ".likelihood[" + names[mi] + "].size", lik[mi].size(), "K");
        for (int e = 0; e < st.k; ++e) {
          if (static_cast<int>(lik[mi][e].size()) != sym ||
              static_cast<int>(cnt[mi][e].size()) != sym)
            return InvalidField(
                where + ".likelihood[" + names[mi] + "][" + std::to_string(e) + "].size",
                lik[mi][e].size(), "1 + K*confidence_bins symbols");
          double sum = 0;
          for (int q = 0; q < sym; ++q) {
            if (!(lik[mi][e][q] > 0 && lik[mi][e][q] <= 1))
              return InvalidField(where + ".likelihood", lik[mi][e][q], "0 < p <= 1");
            sum += lik[mi][e][q];
            st.log_lik[mi][e * sym + q] = std::log(lik[mi][e][q]);
            st.counts[mi][e * sym + q] = cnt[mi][e][q];
          }
          if (std::abs(sum - 1.0) > kTableSumTolerance)
            return InvalidField(
                where + ".likelihood[" + names[mi] + "][" + std::to_string(e) + "] sum", sum,
                "sums to 1");
        }
      }
    }
    f.options_.lambda_us = opt.lambda_us;
    for (auto& st : f.states_) f.Solve(st);
    // The stored policy must be the one the tables give (it is re-solved, deterministically).
    for (int s = 0; s < task.num_states(); ++s) {
      const auto& st = f.states_[s];
      if (st.k < 2) continue;
      const auto stored = states[s].at("policy").get<std::vector<std::vector<int>>>();
      if (stored != st.action)
        return absl::InvalidArgumentError("fusion model: states[" + std::to_string(s) +
                                          "].policy does not match its tables and options");
    }
    return f;
  } catch (const Json::exception& e) {
    return absl::InvalidArgumentError(std::string("fusion model: ") + e.what());
  }
}

absl::Status ValidateFusionOptions(const FusionOptions& o, std::string_view where) {
  static const OptionTable rules = {
      PMON_OPTION_GE(confidence_bins, 1),
      PMON_OPTION_GT(laplace, 0),
      PMON_OPTION_GE(posterior_grid, 1),
      PMON_OPTION_GT(lambda_us, 0),
      PMON_OPTION_GT(tau, 0),
      PMON_OPTION_LE(tau, 1),
  };
  v1::FusionOptions m;
  m.set_confidence_bins(o.confidence_bins);
  m.set_laplace(o.laplace);
  m.set_posterior_grid(o.posterior_grid);
  m.set_lambda_us(o.lambda_us);
  m.set_tau(o.tau);
  return CheckOptions(m, where, rules);
}

absl::StatusOr<Policy> ParsePolicy(std::string_view name, std::span<const std::string> monitors) {
  Policy p;
  if (AllowedKind(name, &p.kind)) return p;
  for (int j = 0; j < static_cast<int>(monitors.size()); ++j) {
    if (monitors[j] == name) return Policy{PolicyKind::kSingle, j};
  }
  std::string allowed =
      "one of product, calibrated_product, majority, highest_confidence, fixed_order, "
      "controller";
  for (const auto& m : monitors) allowed += ", " + m;
  allowed += " (a monitor's name: that monitor alone)";
  return InvalidField("policy", "'" + std::string(name) + "'", allowed);
}

int FusionModel::admissible_size(int state) const {
  return state >= 0 && state < num_states() ? states_[state].k : 0;
}

int FusionModel::max_admissible_size() const {
  int k = 0;
  for (const auto& st : states_) k = std::max(k, st.k);
  return k;
}

PolicyFusion::PolicyFusion(std::shared_ptr<const FusionModel> model, Policy policy)
    : model_(std::move(model)), policy_(policy) {
  const int m = static_cast<int>(model_->monitors().size());
  set_index_.resize(m);
  std::iota(set_index_.begin(), set_index_.end(), 0);
}

absl::StatusOr<PolicyFusion> PolicyFusion::Create(std::shared_ptr<const FusionModel> model,
                                                  Policy policy,
                                                  std::span<const std::string> set_monitors) {
  if (!model) return absl::InvalidArgumentError("fusion model: null");
  const auto& names = model->monitors();
  if (policy.kind == PolicyKind::kSingle &&
      (policy.monitor < 0 || policy.monitor >= static_cast<int>(names.size())))
    return InvalidField("policy.monitor", policy.monitor, "an index into the model's monitors");
  auto list = [](std::span<const std::string> v) {
    std::string s;
    for (const auto& n : v) s += (s.empty() ? "" : ", ") + n;
    return "[" + s + "]";
  };
  for (const auto& n : set_monitors) {
    if (std::find(names.begin(), names.end(), n) == names.end())
      return absl::FailedPreconditionError(
          "monitor '" + n +
          "' is loaded but the fusion model does not know it (the model was "
          "calibrated for " +
          list(names) + "); calibrate a model that includes it or unload it");
  }
  PolicyFusion f(std::move(model), policy);
  for (std::size_t j = 0; j < names.size(); ++j) {
    const auto it = std::find(set_monitors.begin(), set_monitors.end(), names[j]);
    if (it == set_monitors.end())
      return absl::FailedPreconditionError("the fusion model's monitor '" + names[j] +
                                           "' is not loaded (loaded: " + list(set_monitors) +
                                           "); load it or calibrate a model without it");
    f.set_index_[j] = static_cast<int>(it - set_monitors.begin());
  }
  return f;
}

std::string PolicyFusion::name() const { return policy_.Name(model_->monitors()); }

bool PolicyFusion::sequential() const {
  return policy_.kind == PolicyKind::kController || policy_.kind == PolicyKind::kFixedOrder ||
         policy_.kind == PolicyKind::kSingle;
}

void PolicyFusion::Fuse(std::span<const MonitorAnswer> outputs, FusedVerdict& out) const {
  product_.Fuse(outputs, out);
}

namespace {

const MonitorAnswer& NoAnswer() {
  static const MonitorAnswer kNone;  // code kNotTrained: not ok()
  return kNone;
}

void Fill(const FusionModel& model, int state, const Decision& d,
          const MonitorAnswer* const* answers, FusedVerdict& out) {
  out.best = d.best;
  out.confidence = d.confidence;
  out.monitors_used = std::popcount(d.ran);
  const int k = static_cast<int>(out.log_posterior.size());
  if (k == 0) return;
  if (state >= 0 && state < model.num_states() && k > 1) {
    model.LogPosteriorOf(state, d.ran, answers, out.log_posterior);
  } else {
    for (int e = 0; e < k; ++e) out.log_posterior[e] = e == d.best ? 0.0 : -kInf;
  }
}

}  // namespace

void PolicyFusion::FuseInState(int state, std::span<const MonitorAnswer> outputs,
                               FusedVerdict& out) const {
  const int m = static_cast<int>(model_->monitors().size());
  const MonitorAnswer* answers[kMaxFusionMonitors] = {};
  for (int j = 0; j < m; ++j) {
    const int i = set_index_[j];
    if (i < static_cast<int>(outputs.size()) && outputs[i].name == model_->monitors()[j])
      answers[j] = &outputs[i];
  }
  const MonitorAnswer* const* a = answers;
  const Decision d = model_->Decide(policy_, state, [a](int j) -> const MonitorAnswer& {
    return a[j] ? *a[j] : NoAnswer();
  });
  Fill(*model_, state, d, answers, out);
}

void PolicyFusion::Decide(int state, int num_monitors,
                          const std::function<const MonitorAnswer&(int monitor)>& run,
                          FusedVerdict& out) const {
  struct Ctx {
    const PolicyFusion* self;
    const std::function<const MonitorAnswer&(int)>* run;
    int num_monitors;
    const MonitorAnswer* answers[kMaxFusionMonitors];  // monitors not run: "no answer" in Fill
  } ctx{this, &run, num_monitors, {}};
  const Decision d = model_->Decide(policy_, state, [c = &ctx](int j) -> const MonitorAnswer& {
    const int i = c->self->set_index_[j];
    if (i >= c->num_monitors) return NoAnswer();
    const MonitorAnswer& a = (*c->run)(i);
    if (a.name != c->self->model_->monitors()[j]) return NoAnswer();
    c->answers[j] = &a;
    return a;
  });
  Fill(*model_, state, d, ctx.answers, out);
}

}  // namespace pmon
