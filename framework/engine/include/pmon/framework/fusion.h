#pragma once
// Fusion of several monitors per contact state (DESIGN §6, docs/fusion.md): calibration, the
// calibrated product rule, the sensory perception controller (a policy over which monitor to run
// next or to stop, solved offline by backward induction), and the simple rules to compare.
//
// Calibration. For every contact state s (its admissible set E_s, K = |E_s| events) and monitor m,
// the monitor's answer for a window is reduced to one output symbol
//   o = 0                                       no usable answer (code ≠ kOk, or no finite score)
//   o = 1 + best·B + bin(confidence)            best ∈ [0, K), bin ∈ [0, B)
// where the B confidence bins split [1/K, 1] (eq. 18's confidence cannot fall below 1/K) into equal
// parts. On held-out labelled windows, P(o | e, m) = (n(o, e) + α) / (n(e) + α·S) with Laplace
// pseudo-count α and S = 1 + K·B symbols. States with K = 1 need no fusion (the one event is the
// answer, no monitor runs).
//
// Combination. posterior(e) ∝ prior(e) · Π_{m ran} P(o_m | e, m), in the log domain. The prior
// is uniform over E_s (the simulated and recorded sets are balanced; the task file carries no
// event frequencies).
//
// Controller. Per state, the decision state is (R, p): R the set of monitors already run
// (bit mask), p the posterior discretised on the simplex grid {n/G : n ∈ ℕ^K, Σn = G}. Actions:
// stop and declare argmax p, with expected cost λ·(1 − max p); or run monitor m ∉ R at cost c_m
// (its measured mean compute, µs) and move to (R ∪ {m}, grid(Bayes(p, o))) with probability
// Σ_e p_e P(o | e, m). V(R, p) = min(stop, min_m c_m + Σ_o P(o | p, m) V(R ∪ {m}, p'_o)), solved by
// backward induction over |R| = M, M−1, …, 0 (every monitor runs at most once, so the recursion
// is finite and exact on the grid). λ is the misclassification cost in µs of compute: the
// trade-off. Online the posterior is kept exact and only snapped to the grid to look the action
// up; the verdict is the argmax of the exact posterior. The model assumes the monitors' outputs
// are conditionally independent given the event (as the product rule does).
//
// Serialisation: JSON, {"format":"pmon.fusion","version":1,…} holding the options, the monitors
// and their costs, per state the calibration tables and the solved policy (docs/fusion.md).
//
// Threading: a FusionModel is immutable after Calibrate/FromJson (SolvePolicy mutates it: call it
// before sharing); Decide and the const methods may be called from several threads at once.
// Allocation: Decide, LogPosterior, NextMonitor and ExpectedCost do not allocate for states of up
// to 16 admissible events (their per-call buffers live on the stack; larger K uses the heap).

#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "absl/status/statusor.h"
#include "pmon/framework/monitor_plugin.h"
#include "pmon/framework/pipeline.h"
#include "pmon/framework/task_model.h"

namespace pmon {

inline constexpr char kFusionFormat[] = "pmon.fusion";
inline constexpr int kFusionVersion = 1;
// At most this many monitors (the controller enumerates the 2^M subsets of monitors run).
inline constexpr int kMaxFusionMonitors = 8;
// At most this many grid points per state and subset; a larger K·G is rejected by Calibrate
// (INVALID_ARGUMENT naming posterior_grid) rather than silently coarsened.
inline constexpr int kMaxGridPoints = 200000;

// A monitor's answer is pipeline.h's MonitorAnswer (ok(), best, confidence, log_scores,
// compute_ns): the fusion reads it as the pipeline or the calibration recorded it.

struct FusionOptions {
  int confidence_bins = 3;     // B ≥ 1
  double laplace = 1.0;        // α > 0, pseudo-count per (event, symbol)
  int posterior_grid = 20;     // G ≥ 1: grid step 1/G on the simplex
  double lambda_us = 20000.0;  // misclassification cost, in µs of compute (> 0)
  double tau = 0.9;            // the fixed-order rule's confidence threshold, in (0, 1]
  std::vector<int> order;      // fixed-order rule's monitor order; empty: cheapest first
  // Per monitor (the calibration's order), µs per window, used instead of the measured mean
  // (config.proto FusionOptions.cost_us says why); 0 for a monitor, or empty: measured.
  std::vector<double> cost_us;
};

// One held-out window: the state it happened in, the true event as an index into that state's
// admissible set, and every monitor's answer (same order as the model's monitors).
struct CalibrationExample {
  int state = -1;
  int truth = -1;
  std::vector<MonitorAnswer> answers;
};

// Output symbol of an answer in a state with K admissible events and B bins (see the top).
int OutputSymbol(const MonitorAnswer& a, int k, int bins);

// The simple rules and the controller (DESIGN §6.4).
enum class PolicyKind {
  kSingle,             // one monitor alone (its own argmax)
  kProduct,            // run all, product of their normalised scores (ProductFusion)
  kCalibratedProduct,  // run all, calibrated product (§6.2)
  kMajority,           // run all, majority of argmaxes; ties: highest summed confidence
  kHighestConfidence,  // run all, the answer of the most confident monitor
  kFixedOrder,         // run in order until the calibrated posterior's max ≥ τ
  kController,         // the sensory perception controller (§6.3)
};

struct Policy {
  PolicyKind kind = PolicyKind::kController;
  int monitor = -1;                                               // kSingle only
  std::string Name(std::span<const std::string> monitors) const;  // e.g. "hmm", "controller"
};

struct Decision {
  int best = -1;          // index into the admissible set, −1: no answer
  double confidence = 0;  // the policy's own confidence of `best`
  std::uint32_t ran = 0;  // bit m set: monitor m was run
  double compute_us = 0;  // Σ compute_us() of the monitors run
};

class FusionModel {
 public:
  FusionModel() = default;

  // Calibrates on held-out windows and solves the controller's policy. `monitors` names the
  // monitors (≤ kMaxFusionMonitors), `cost_us` their mean compute per window (µs, ≥ 0, finite).
  // Errors (INVALID_ARGUMENT naming the field and value): bad options, sizes that disagree, a state
  // or truth out of range, an answer's best out of range.
  static absl::StatusOr<FusionModel> Calibrate(const TaskModel& task,
                                               std::vector<std::string> monitors,
                                               std::vector<double> cost_us,
                                               std::span<const CalibrationExample> examples,
                                               const FusionOptions& options);

  // Re-solves every state's controller policy with another trade-off λ (µs per error).
  absl::Status SolvePolicy(double lambda_us);

  // log P(o | e, m) for state s, monitor m, admissible index e, symbol o.
  double LogLikelihood(int state, int monitor, int event, int symbol) const;
  // Calibrated log posterior over the admissible set from the monitors in `ran` (bit mask);
  // `answers` indexed by monitor (entries not in `ran` are not read). Normalised.
  void LogPosterior(int state, std::uint32_t ran, std::span<const MonitorAnswer> answers,
                    std::span<double> log_posterior) const;
  // The same over answers[j] (null: no answer), j < number of monitors.
  void LogPosteriorOf(int state, std::uint32_t ran, const MonitorAnswer* const* answers,
                      std::span<double> log_posterior) const;
  // The controller's action for (ran, posterior): a monitor index, or −1 to stop.
  int NextMonitor(int state, std::uint32_t ran, std::span<const double> log_posterior) const;
  // The controller's expected cost V(∅, prior) of state s (µs), from the solved policy.
  double ExpectedCost(int state) const;

  // Runs a policy in state `state`. `run(m)` runs monitor m (once; the policy never asks twice) and
  // returns its answer, which must stay valid until Decide returns (it is read, not copied);
  // sequential policies call it only for the monitors they need. Does not allocate for states of
  // up to 16 admissible events (per-call buffers on the stack), beyond what `run` does.
  Decision Decide(const Policy& policy, int state,
                  const std::function<const MonitorAnswer&(int)>& run) const;

  // Every policy this model can run: each monitor alone, product, calibrated product, majority,
  // highest confidence, fixed order, controller.
  std::vector<Policy> Policies() const;

  const std::vector<std::string>& monitors() const { return monitors_; }
  const std::vector<double>& cost_us() const { return cost_us_; }
  const FusionOptions& options() const { return options_; }
  int num_states() const { return static_cast<int>(states_.size()); }
  // K of state s (its admissible events), 0 when out of range; and the largest K of the task.
  int admissible_size(int state) const;
  int max_admissible_size() const;
  std::vector<int> FixedOrder() const;  // options.order, or monitors sorted by cost

  std::string ToJson() const;
  // Validates format, version, sizes and that every probability table is normalised; errors name
  // the field (INVALID_ARGUMENT) — a model that does not match the task is FAILED_PRECONDITION.
  static absl::StatusOr<FusionModel> FromJson(std::string_view json, const TaskModel& task);

 private:
  struct StateModel {
    int k = 0;                        // admissible events
    std::vector<std::string> events;  // their names
    std::vector<double> log_prior;    // K
    // log P(o | e, m): [m][e·S + o], S = 1 + K·B
    std::vector<std::vector<double>> log_lik;
    std::vector<std::vector<int>> counts;  // the same layout, raw counts (for the report)
    // Controller: grid points (K ints each, flattened), and per mask the action per point.
    std::vector<int> grid;
    std::vector<std::vector<int>> action;               // [mask][point]: monitor or −1
    std::vector<double> value0;                         // V(∅, point)
    std::unordered_map<std::uint64_t, int> grid_index;  // Σ n_i·(G+1)^i → point
    bool calibrated = false;  // false: no held-out window of this state (policies fall back)
  };
  int Symbols(const StateModel& s) const { return 1 + s.k * options_.confidence_bins; }
  int GridIndex(const StateModel& s, std::span<const double> log_posterior) const;
  void Solve(StateModel& s) const;
  void CacheFixedOrder();

  std::vector<std::string> monitors_;
  std::vector<double> cost_us_;
  FusionOptions options_;
  std::vector<int> fixed_order_;  // FixedOrder(), cached by Calibrate
  std::vector<StateModel> states_;
};

// The rule table of the options (pmon.v1.FusionOptions): confidence_bins >= 1, laplace > 0,
// posterior_grid >= 1, lambda_us > 0, 0 < tau <= 1. Calibrate and ParseFusionOptions check it;
// INVALID_ARGUMENT "<where>.<field> = <v>. Violated constraint: <rule>".
absl::Status ValidateFusionOptions(const FusionOptions& options, std::string_view where);

// The policy a name denotes: a monitor's name (that monitor alone) or one of "product",
// "calibrated_product", "majority", "highest_confidence", "fixed_order", "controller" (the names
// Policy::Name gives). INVALID_ARGUMENT naming the value and the allowed names otherwise.
absl::StatusOr<Policy> ParsePolicy(std::string_view name, std::span<const std::string> monitors);

// Fusion options from JSON (pmon.v1.FusionOptions): {"confidence_bins", "laplace",
// "posterior_grid", "lambda_us", "tau", "order":[monitor names], "comment"} (every key optional,
// absent keys keep the defaults above; "" = {}). `order` names are resolved against `monitors`.
// Unknown keys, wrong types, values out of range and unknown or repeated names are
// INVALID_ARGUMENT naming the key. Implemented over the typed path (config.h).
absl::StatusOr<FusionOptions> ParseFusionOptions(std::string_view json,
                                                 std::span<const std::string> monitors);

// A FusionModel policy behind the pipeline's Fusion interface, so a Pipeline (and the monitor
// server) can run it.
//
// Monitor order. The pipeline indexes its monitors in its monitor set's order (the server's is
// alphabetical), the model in its own (calibration) order. Create resolves the mapping model
// monitor j → set index once, by name; the two-argument constructor assumes the set lists the
// model's monitors in the model's order. At run time an output whose name is not the model's
// monitor j, or a set index beyond the pipeline's num_monitors, counts as "no answer" for j (a
// set that changed under a running window degrades to fewer monitors, never to a wrong mapping).
//
// kController, kFixedOrder and kSingle are sequential (the pipeline runs only what Decide asks
// for, so the controller saves the compute of the monitors it does not need); the others run
// every monitor and fuse in FuseInState. Fuse without a state is the plain product.
//
// The answers are read where the pipeline keeps them (no copy, no conversion): the model's monitor
// j reads the answer at set_index()[j], and an answer named otherwise than the model's monitor j
// counts as "no answer".
//
// Threading: immutable after Create; Fuse/FuseInState/Decide may be called from several threads
// at once (their buffers are on the stack). Allocation: none for states of up to 16 admissible
// events; `out.log_posterior` must be sized by the caller (the pipeline does).
class PolicyFusion final : public Fusion {
 public:
  PolicyFusion(std::shared_ptr<const FusionModel> model, Policy policy);
  // `set_monitors[i]` names the pipeline's monitor i. FAILED_PRECONDITION, naming the monitor,
  // when the set has a monitor the model does not know or lacks one of the model's monitors;
  // INVALID_ARGUMENT when the model is null or a kSingle policy's monitor is out of range.
  static absl::StatusOr<PolicyFusion> Create(std::shared_ptr<const FusionModel> model,
                                             Policy policy,
                                             std::span<const std::string> set_monitors);

  std::string name() const override;
  void Fuse(std::span<const MonitorAnswer> outputs, FusedVerdict& out) const override;
  void FuseInState(int state, std::span<const MonitorAnswer> outputs,
                   FusedVerdict& out) const override;
  bool sequential() const override;
  void Decide(int state, int num_monitors,
              const std::function<const MonitorAnswer&(int monitor)>& run,
              FusedVerdict& out) const override;

  const FusionModel& model() const { return *model_; }
  const Policy& policy() const { return policy_; }
  // set_index()[j]: the pipeline's index of the model's monitor j.
  const std::vector<int>& set_index() const { return set_index_; }

 private:
  std::shared_ptr<const FusionModel> model_;
  Policy policy_;
  ProductFusion product_;
  std::vector<int> set_index_;
};

}  // namespace pmon
