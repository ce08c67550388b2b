#pragma once
// A belief over the contact states of a task, kept up to date by a forward filter over the task's
// contact network (an HMM whose hidden states are the contact states and whose "observations"
// are the detected events' windows), so that a monitor can keep track without being told the
// state.
//
// At every detected event (a trigger of the event detector) with window Y:
//
//   P(t | Y) ∝ (1 − p_fa − p_miss) · Σ_s P(s) Σ_{e: s→t} P(e|s) · L(e)          one change
//            +  p_fa             · P(t) · L_none                                false alarm
//            +  p_miss           · Σ_u Q(u) Σ_{e: u→t} P(e|u) · L(e)            two changes
//   with Q(u) = Σ_s P(s) Σ_{e: s→u} P(e|s)                                      (the missed one)
//
// L(e) = exp(log_likelihood[e]) is the calibrated likelihood of the window under event e (the
// fusion calibration's P(outputs | e), or a plugin's score): only ratios matter, so any common
// offset cancels. L_none is the likelihood of the window under "no change" (the trigger was
// noise). P(e|s) = 1/|admissible(s)| (no event is preferred a priori). A state without admissible
// events (the goal) can only stay. Finally the belief is mixed with `floor` of the uniform
// distribution, so that no state is ever excluded for good: one wrong likelihood costs a few
// updates, not the rest of the trial (belief_test.cc, Recovery).
//
// The filter runs in the linear domain after shifting every log-likelihood by their maximum
// (exp of a shifted value is ≤ 1 and the largest is exactly 1): no under- or overflow for any
// finite input; a likelihood of −inf is an impossible event.
//
// Threading: a BeliefTracker is a plain value; one per stream, not shared between threads.
// Allocation: Create allocates every buffer (O(states + events)); Update, SetCertain, TopK,
// Candidates and the accessors allocate nothing and do not throw (the hot path).
//
//   auto tracker = pmon::belief::BeliefTracker::Create(task, {.p_false_alarm = 0.02,
//                                                             .p_missed = 0.01});
//   std::vector<double> loglik(task.num_events(), -INFINITY);   // once, outside the hot path
//   for (int e : tracker->Candidates()) loglik[e] = Score(window, e);
//   tracker->Update(loglik, /*log_likelihood_none=*/log_none);
//   int hard = tracker->HardState();          // argmax
//   double h = tracker->EntropyBits();
//   tracker->SetCertain(state_from_contact_state_update);

#include <cstddef>
#include <span>
#include <vector>

#include "absl/status/statusor.h"
#include "pmon/framework/pipeline.h"
#include "pmon/framework/task_model.h"

namespace pmon::belief {

struct BeliefOptions {
  double p_false_alarm = 0.02;  // P(the trigger was no change), in [0, 1)
  double p_missed = 0.01;       // P(two changes, the first undetected), in [0, 1); sum < 1
  double floor = 1e-6;          // uniform mixing weight after each update, in [0, 0.5)
  // A state whose probability is at least this contributes its admissible events to Candidates().
  double candidate_mass = 1e-4;  // in (0, 1]
  // log L_none when Update is called without one: log of the calibrated probability that a
  // no-change window produces the monitors' outputs. 0 = as likely as an event of likelihood 1.
  double log_likelihood_none = 0.0;
};

// A state and its probability: the pipeline's type (framework/pipeline.h), which verdicts carry.
using StateProbability = ::pmon::StateProbability;

class BeliefTracker {
 public:
  // INVALID_ARGUMENT naming the option and the violated rule; FAILED_PRECONDITION for a task
  // without states. The belief starts certain in the task's initial state.
  static absl::StatusOr<BeliefTracker> Create(const TaskModel& task, const BeliefOptions& options);

  // The events to score for the next Update: every event admissible from a state that holds at
  // least candidate_mass now or after one (missed) change. A view into the tracker, valid until
  // the next Update or SetCertain.
  std::span<const int> Candidates() const { return candidates_; }

  // One detected event. `log_likelihood` has one entry per task event (size num_events, else
  // false is returned and nothing changes); entries of events outside Candidates() are ignored
  // (treated as −inf); NaN counts as −inf. Returns false, leaving the belief unchanged, when no
  // branch has any mass (every likelihood −inf and p_false_alarm = 0).
  bool Update(std::span<const double> log_likelihood);
  bool Update(std::span<const double> log_likelihood, double log_likelihood_none);

  // A ContactStateUpdate: the belief becomes certain (the state index must be valid; an invalid
  // one returns false and changes nothing).
  bool SetCertain(int state);

  std::span<const double> probabilities() const { return belief_; }  // per state, sums to 1
  int HardState() const;                                             // argmax (lowest on ties)
  double EntropyBits() const;                                        // Σ −p log2 p
  // The k most probable states, most probable first, written into `out` (k = out.size(), at most
  // num_states); returns how many were written.
  std::size_t TopK(std::span<StateProbability> out) const;
  // Which branch carried the most posterior mass at the last Update: 0 one change, 1 false
  // alarm, 2 missed event (for logs and tests).
  int last_branch() const { return last_branch_; }
  const BeliefOptions& options() const { return options_; }

 private:
  BeliefTracker() = default;
  void RefreshCandidates();

  BeliefOptions options_;
  int states_ = 0, events_ = 0;
  std::vector<int> from_, to_;         // per event
  std::vector<double> p_event_;        // P(e | from(e)) = 1/|admissible(from(e))|
  std::vector<char> has_events_;       // per state
  std::vector<double> belief_, one_, miss_, stay_, predicted_, weight_;
  std::vector<int> candidates_;
  std::vector<char> is_candidate_;
  int last_branch_ = 0;
};

}  // namespace pmon::belief
