// Longer than 600 lines: the search (Prepare, Choose with its per-state selection, the fast
// scorer over the stored H² series) is one class sharing those series; splitting it would pass
// them across files for no reader's benefit.
#include "pmon/eval/detector_calibration.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <tuple>
#include <utility>
#include <nlohmann/json.hpp>

#include "pmon/eval/grouped_folds.h"
#include "pmon/framework/dataset.h"
#include "pmon/framework/features.h"
#include "pmon/framework/status.h"

namespace pmon::eval {
namespace {

// The storage cutoff of a combination's H² series: samples under its 90th percentile are never
// above a candidate threshold of the F1 search (which starts at the 95th over training trials).
constexpr double kStoredQuantile = 0.90;
constexpr double kSearchLowQuantile = 0.95;
constexpr int kThresholdSteps = 16;
constexpr double kStateBeliefLagS = 0.5;  // see StatesOf

struct Change {
  std::int64_t index;
  std::string event;
};

struct Rec {
  std::string trial;
  std::vector<Sample> samples;
  std::vector<Change> changes;
  // Where the believed contact state changes (sample index, state name), from the labels (the
  // first label's state is the labelled span's source state); ids: Search::Prepare.
  std::vector<std::pair<std::int64_t, std::string>> states;
  std::vector<int> state_ids;  // per `states` entry
  int source_state = -1;       // state id of the first label
  std::int64_t first = 0;  // the first label's sample: the labelled span starts here
  double minutes = 0;
};

struct Point {
  std::int64_t count;  // the detector's sample count (NaN samples are skipped by it)
  std::int64_t index;  // sample index
  double h2;
  int state;           // the believed contact state there (Rec::state_at), −1 before any label
};

// One (channel set, ΔT) over every record.
struct Combo {
  ChannelSet ch;
  double delta_t_s;
  double cutoff_h2 = 0;
  std::vector<std::vector<Point>> points;  // per record, h2 ≥ cutoff
  std::vector<std::int64_t> valid;         // per record, samples with an H value
  std::vector<std::int64_t> first_count;   // per record, the detector's count at Rec::first
  std::vector<double> quiet_sum, quiet_sum2;
  std::vector<std::int64_t> quiet_n;
};

// A sample the detector skips (event_detector.h: a NaN channel; the norm when every force axis is).
bool Missing(const Sample& s, const ChannelSet& c) {
  if (c.force_norm) {
    return std::isnan(s.wrench[kFx]) && std::isnan(s.wrench[kFy]) && std::isnan(s.wrench[kFz]);
  }
  return std::isnan(s.wrench[c.x]) || std::isnan(s.wrench[c.y]);
}

// Matches triggers to changes (MatchChanges) and adds to `counts` (and, in `rep`, per event and
// the lags).
void Match(const std::vector<Change>& changes, const std::vector<std::int64_t>& triggers,
           std::int64_t tol, double rate, DetectionCounts& counts, DetectionReport* rep,
           std::vector<double>* lags) {
  std::vector<std::int64_t> at(changes.size());
  for (std::size_t c = 0; c < changes.size(); ++c) at[c] = changes[c].index;
  const std::vector<int> hit = MatchChanges(at, triggers, tol);
  int hits = 0;
  std::vector<bool> used(triggers.size(), false);
  for (std::size_t c = 0; c < changes.size(); ++c) {
    if (hit[c] >= 0) {
      ++hits;
      used[hit[c]] = true;
      const double lag = static_cast<double>(triggers[hit[c]] - at[c]) / rate;
      if (lags) lags->push_back(lag);
      if (rep) rep->lags_per_event[changes[c].event].push_back(lag);
    }
    if (rep) {
      auto& pe = rep->per_event[changes[c].event];
      ++pe.labelled;
      pe.hits += hit[c] >= 0;
    }
  }
  counts.labelled += static_cast<int>(changes.size());
  counts.hits += hits;
  counts.false_alarms += static_cast<int>(triggers.size()) - hits;
  // Each false alarm: before the first change whose tolerance window it does not pass, or after
  // the last.
  std::size_t c = 0;
  for (std::size_t t = 0; t < triggers.size(); ++t) {
    if (used[t]) continue;
    while (c < changes.size() && triggers[t] > at[c] + tol) ++c;
    const bool after = c == changes.size();
    (after ? counts.false_alarms_after : counts.false_alarms_before)++;
    if (rep && !changes.empty()) {
      auto& pe = rep->per_event[changes[after ? changes.size() - 1 : c].event];
      ++pe.false_alarms;
      (after ? pe.false_alarms_after : pe.false_alarms_before)++;
    }
  }
}

// Lexicographic: within budget first, then F1, then fewer false alarms per minute.
bool Better(const DetectionCounts& a, const DetectionCounts& b, double budget) {
  const bool fa = a.FalseAlarmsPerMinute() <= budget, fb = b.FalseAlarmsPerMinute() <= budget;
  if (fa != fb) return fa;
  if (!fa && a.FalseAlarmsPerMinute() != b.FalseAlarmsPerMinute()) {
    return a.FalseAlarmsPerMinute() < b.FalseAlarmsPerMinute();
  }
  if (a.F1() != b.F1()) return a.F1() > b.F1();
  return a.FalseAlarmsPerMinute() < b.FalseAlarmsPerMinute();
}

DetectorConfig Config(const DetectorSearch& s, const Combo& c, double delta_f, double holdoff_s,
                      double blank_s = 0) {
  DetectorConfig d;
  d.motion_blank_samples = static_cast<int>(std::lround(blank_s * s.sample_rate_hz));
  d.sample_rate_hz = s.sample_rate_hz;
  d.delta_t_s = c.delta_t_s;
  d.delta_f = delta_f;
  d.holdoff_samples = static_cast<int>(std::lround(holdoff_s * s.sample_rate_hz));
  d.pretrigger_samples = s.pretrigger_samples;
  d.channel_x = c.ch.force_norm ? kFx : c.ch.x;
  d.channel_y = c.ch.force_norm ? kFy : c.ch.y;
  d.force_norm = c.ch.force_norm;
  return d;
}

// The real detector over `samples`; triggers before `first` are not kept and its hold-off ends
// at `first` (dataset.h PlaceWindow's rule at a record's motion start), where the commanded
// motion starts (NotifyMotionStart); at each label the believed state becomes the label's.
std::vector<std::int64_t> TriggersOf(const DetectorConfig& config, const std::vector<Sample>& s,
                                     std::int64_t first,
                                     std::span<const std::pair<std::int64_t, std::string>> states) {
  EventDetector d(config);
  std::vector<std::int64_t> out;
  std::size_t next = 0;
  for (std::size_t i = 0; i < s.size(); ++i) {
    const auto k = static_cast<std::int64_t>(i);
    if (k == first && first > 0) d.ReleaseHoldoff();
    if (k == first) d.NotifyMotionStart();
    while (next < states.size() && states[next].first <= k) d.SetContactState(states[next++].second);
    if (d.Push(s[i]) && k >= first) out.push_back(k);
  }
  return out;
}

// The believed contact state over a record: the first label's from its sample, each later
// label's from kStateBeliefLagS after it (the monitor names a change one observation window after
// detecting it, so the change itself is detected with the source state's threshold).
std::vector<std::pair<std::int64_t, std::string>> StatesOf(const pmon::v1::TrialRecord& r,
                                                           double rate) {
  std::vector<std::pair<std::int64_t, std::string>> out;
  const std::int64_t lag = std::llround(kStateBeliefLagS * rate);
  for (int i = 0; i < r.labels_size(); ++i) {
    const auto& l = r.labels(i);
    out.emplace_back(l.index() + (i > 0 ? lag : 0), l.state());
  }
  return out;
}

struct StateCandidate {
  ChannelSet ch;
  double delta_f;
  DetectionCounts counts;  // of the state's training trials
};

struct PerState {
  FoldChoice single;  // the best single threshold at this ΔT, hold-off and blank
  bool have_single = false;
  std::vector<std::vector<StateCandidate>> per_state;  // by state id
};

class Search {
 public:
  Search(std::vector<Rec> recs, const DetectorSearch& s) : recs_(std::move(recs)), s_(s) {}

  absl::Status Prepare() {
    for (Rec& r : recs_) {
      r.state_ids.clear();
      for (const auto& st : r.states) r.state_ids.push_back(StateId(st.second));
      r.source_state = r.state_ids.empty() ? -1 : r.state_ids.front();
    }
    std::vector<ChannelSet> sets = s_.channels;
    if (sets.empty()) {
      std::vector<int> present;
      for (int a = 0; a < kWrenchAxes; ++a) {
        bool any = false;
        for (const Rec& r : recs_) {
          for (const Sample& x : r.samples) {
            if (!std::isnan(x.wrench[a])) {
              any = true;
              break;
            }
          }
          if (any) break;
        }
        if (any) present.push_back(a);
      }
      if (present.empty()) return absl::InvalidArgumentError("records: every wrench axis is NaN");
      for (std::size_t i = 0; i < present.size(); ++i) {
        for (std::size_t j = i; j < present.size(); ++j) {
          sets.push_back({present[i], present[j], false});
        }
      }
      if (present.front() <= kFz) sets.push_back({kFx, kFy, true});
    }
    const std::int64_t margin = std::llround(s_.quiet_margin_s * s_.sample_rate_hz);
    for (const ChannelSet& set : sets) {
      for (double dt : s_.delta_t_s) {
        Combo c;
        c.ch = set;
        c.delta_t_s = dt;
        DetectorConfig probe = Config(s_, c, 1.0, 0.0);
        PMON_RETURN_IF_ERROR(ValidateDetectorConfig(probe));
        probe.delta_f = 1e300;  // measure only
        std::vector<std::vector<Point>> all(recs_.size());
        std::vector<double> values;
        c.valid.assign(recs_.size(), 0);
        c.first_count.assign(recs_.size(), 0);
        c.quiet_sum.assign(recs_.size(), 0);
        c.quiet_sum2.assign(recs_.size(), 0);
        c.quiet_n.assign(recs_.size(), 0);
        for (std::size_t r = 0; r < recs_.size(); ++r) {
          EventDetector d(probe);
          const Rec& rec = recs_[r];
          std::int64_t count = 0;
          std::size_t next_state = 0;
          int state = -1;
          const std::int64_t last = rec.changes.empty() ? -1 : rec.changes.back().index + margin;
          for (std::size_t i = 0; i < rec.samples.size(); ++i) {
            const auto k_index = static_cast<std::int64_t>(i);
            if (k_index == rec.first) c.first_count[r] = count;
            while (next_state < rec.states.size() && rec.states[next_state].first <= k_index) {
              state = rec.state_ids[next_state++];
            }
            const Sample& smp = rec.samples[i];
            if (Missing(smp, set)) continue;
            d.Push(smp);
            const std::int64_t k = count++;
            if (k < d.lag_samples()) continue;
            const double h2 = d.last_h2();
            all[r].push_back({k, k_index, h2, state});
            values.push_back(h2);
            ++c.valid[r];
            bool quiet = true;
            for (const Change& ch : rec.changes) {
              quiet = quiet && std::llabs(ch.index - k_index) > margin;
            }
            if (s_.exclude_after_last_label && last >= 0 && k_index > last) quiet = false;
            if (quiet) {
              c.quiet_sum[r] += h2;
              c.quiet_sum2[r] += h2 * h2;
              ++c.quiet_n[r];
            }
          }
        }
        if (values.empty()) continue;
        const std::size_t q = static_cast<std::size_t>(kStoredQuantile * (values.size() - 1));
        std::nth_element(values.begin(), values.begin() + q, values.end());
        c.cutoff_h2 = values[q];
        c.points.resize(recs_.size());
        for (std::size_t r = 0; r < recs_.size(); ++r) {
          for (const Point& p : all[r]) {
            if (p.h2 >= c.cutoff_h2) c.points[r].push_back(p);
          }
        }
        combos_.push_back(std::move(c));
      }
    }
    if (combos_.empty()) return absl::InvalidArgumentError("records too short for every ΔT");
    return absl::OkStatus();
  }

  // The best detector on the records `train` (indices).
  FoldChoice Choose(const std::vector<int>& train, int* candidates) {
    FoldChoice best;
    bool have = false;
    int n = 0;
    const double budget = s_.false_alarm_budget_per_min;
    std::vector<bool> seen(state_names_.size(), false);  // source states of the training trials
    for (int r : train) {
      if (recs_[r].source_state >= 0) seen[recs_[r].source_state] = true;
    }
    // (ΔT, hold-off, blank, channel set: x, y, norm; −1, −1, 0 with channels_per_state)
    std::map<std::tuple<double, double, double, int, int, bool>, PerState> per_state;
    for (const Combo& c : combos_) {
      const std::vector<double> thresholds = Thresholds(c, train);
      if (thresholds.empty()) continue;
      for (double hs : s_.holdoff_s) {
        for (double bs : s_.motion_blank_s) {
          // One threshold everywhere. Thresholds that score equally best form a run; its middle
          // one keeps the widest margin to both the noise below and the events above.
          std::vector<FoldChoice> tied;
          // Per threshold, the counts of the training trials of each source state.
          std::vector<std::vector<DetectionCounts>> by_state(thresholds.size());
          for (std::size_t k = 0; k < thresholds.size(); ++k) {
            const DetectorConfig cfg = Config(s_, c, thresholds[k], hs, bs);
            ++n;
            DetectionCounts counts =
                Score(c, cfg, train, s_.threshold_per_state ? &by_state[k] : nullptr);
            if (tied.empty() || Better(counts, tied.front().train, budget)) {
              tied = {{cfg, counts}};
            } else if (!Better(tied.front().train, counts, budget)) {
              tied.push_back({cfg, counts});
            }
          }
          const FoldChoice& mid = tied[tied.size() / 2];
          if (!have || Better(mid.train, best.train, budget)) {
            best = mid;
            have = true;
          }
          if (!s_.threshold_per_state) continue;
          const bool any = s_.channels_per_state;
          PerState& ps = per_state[{c.delta_t_s, hs, bs, any ? -1 : c.ch.x, any ? -1 : c.ch.y,
                                    !any && c.ch.force_norm}];
          ps.per_state.resize(seen.size());
          if (!ps.have_single || Better(mid.train, ps.single.train, budget)) {
            ps.single = mid;
            ps.have_single = true;
          }
          if (any && c.ch.force_norm) continue;  // per-state channels are axes
          for (std::size_t st = 0; st < seen.size(); ++st) {
            if (!seen[st]) continue;
            for (std::size_t k = 0; k < thresholds.size(); ++k) {
              ps.per_state[st].push_back({c.ch, thresholds[k], by_state[k][st]});
            }
          }
        }
      }
    }
    // A threshold per source state, for each channel set (or, channels_per_state, across them),
    // ΔT, hold-off and blank: for a price λ of a false alarm in hits, each state takes the
    // threshold (and channel set) maximising hits − λ·false alarms (ties: the middle threshold of
    // the first tied channel set); the λ whose summed counts are best by the criterion is scored
    // exactly (the real detector) and competes with the rest.
    for (auto& [key, ps] : per_state) {
      if (!ps.have_single) continue;
      DetectorConfig base = ps.single.detector;  // states not listed: the best single threshold
      if (s_.channels_per_state && base.force_norm) {
        base.force_norm = false;
        base.channel_x = kFx;
        base.channel_y = kFy;
      }
      FoldChoice pick;
      bool have_pick = false;
      for (double lambda : {0.0, 0.1, 0.3, 1.0, 3.0, 10.0, 30.0, 100.0, 1e6}) {
        DetectorConfig cfg = base;
        DetectionCounts sum;
        for (std::size_t st = 0; st < ps.per_state.size(); ++st) {
          const std::vector<StateCandidate>& cand = ps.per_state[st];
          if (cand.empty()) continue;
          double top = -std::numeric_limits<double>::infinity();
          for (const StateCandidate& x : cand) {
            top = std::max(top, x.counts.hits - lambda * x.counts.false_alarms);
          }
          std::vector<std::size_t> at;
          for (std::size_t i = 0; i < cand.size(); ++i) {
            const StateCandidate& x = cand[i];
            if (x.counts.hits - lambda * x.counts.false_alarms != top) continue;
            if (!at.empty() && (x.ch.x != cand[at[0]].ch.x || x.ch.y != cand[at[0]].ch.y)) continue;
            at.push_back(i);
          }
          const StateCandidate& x = cand[at[at.size() / 2]];
          sum.Add(x.counts);
          const bool own = s_.channels_per_state;
          cfg.delta_f_by_state.push_back(
              {state_names_[st], x.delta_f, own ? x.ch.x : -1, own ? x.ch.y : -1});
        }
        std::sort(cfg.delta_f_by_state.begin(), cfg.delta_f_by_state.end(),
                  [](const auto& a, const auto& b) { return a.state < b.state; });
        if (!have_pick || Better(sum, pick.train, budget)) {
          pick = {cfg, sum};
          have_pick = true;
        }
      }
      if (!have_pick) continue;
      ++n;
      pick.train = ScoreReal(pick.detector, train);
      if (Better(pick.train, best.train, budget)) best = pick;
    }
    if (candidates) *candidates = n;
    return best;
  }

 private:
  int StateId(const std::string& name) {
    for (std::size_t i = 0; i < state_names_.size(); ++i) {
      if (state_names_[i] == name) return static_cast<int>(i);
    }
    state_names_.push_back(name);
    return static_cast<int>(state_names_.size() - 1);
  }

  // The candidate ΔF values of a channel set and ΔT on the training trials (the rule's).
  std::vector<double> Thresholds(const Combo& c, const std::vector<int>& train) const {
    std::vector<double> thresholds;
    if (s_.rule == ThresholdRule::kSigmaRule) {
      double sum = 0, sum2 = 0;
      std::int64_t m = 0;
      for (int r : train) {
        sum += c.quiet_sum[r];
        sum2 += c.quiet_sum2[r];
        m += c.quiet_n[r];
      }
      if (m < 2) return thresholds;
      const double mean = sum / m;
      const double var = std::max(0.0, (sum2 - m * mean * mean) / (m - 1));
      thresholds.push_back(std::sqrt(mean + s_.k_sigma * std::sqrt(var)));
    } else {
      std::vector<double> v;
      std::int64_t total = 0;
      for (int r : train) {
        total += c.valid[r];
        for (const Point& p : c.points[r]) v.push_back(p.h2);
      }
      if (v.empty()) return thresholds;
      std::sort(v.begin(), v.end(), std::greater<>());
      const std::size_t rank = std::min<std::size_t>(
          v.size() - 1, static_cast<std::size_t>((1.0 - kSearchLowQuantile) * total));
      const double lo = std::sqrt(std::max(v[rank], c.cutoff_h2)), hi = std::sqrt(v.front());
      for (int k = 0; k < kThresholdSteps; ++k) {
        thresholds.push_back(lo * std::pow(hi / lo, k / double(kThresholdSteps - 1)));
      }
    }
    std::erase_if(thresholds, [](double df) { return !(df > 0) || !std::isfinite(df); });
    return thresholds;
  }

  // Equivalent to running EventDetector(cfg) (one threshold, the combination's channels) over
  // the records (TriggersOf), from the stored points; falls back to the real detector when the
  // threshold is under the storage cutoff. `per_state` (optional): the counts of each source
  // state's trials, indexed by state id.
  DetectionCounts Score(const Combo& c, const DetectorConfig& cfg, const std::vector<int>& train,
                        std::vector<DetectionCounts>* per_state) {
    DetectionCounts counts;
    if (per_state) per_state->assign(state_names_.size(), DetectionCounts{});
    const double thr2 = cfg.delta_f * cfg.delta_f;
    const std::int64_t tol = std::llround(s_.tolerance_s * s_.sample_rate_hz);
    std::vector<std::int64_t> triggers;
    for (int r : train) {
      const Rec& rec = recs_[r];
      triggers.clear();
      if (thr2 < c.cutoff_h2) {
        triggers = TriggersOf(cfg, rec.samples, rec.first, rec.states);
      } else {
        std::int64_t until = -1;
        const std::int64_t blank_until = c.first_count[r] + cfg.motion_blank_samples;
        for (const Point& p : c.points[r]) {
          if (p.index < rec.first) continue;
          if (p.h2 >= thr2 && p.count > until && p.count >= blank_until) {
            triggers.push_back(p.index);
            until = p.count + cfg.holdoff_samples;
          }
        }
      }
      DetectionCounts one;
      Match(rec.changes, triggers, tol, s_.sample_rate_hz, one, nullptr, nullptr);
      one.minutes = rec.minutes;
      counts.Add(one);
      if (per_state && rec.source_state >= 0) (*per_state)[rec.source_state].Add(one);
    }
    return counts;
  }

  // The real detector over the records `train`.
  DetectionCounts ScoreReal(const DetectorConfig& cfg, const std::vector<int>& train) const {
    DetectionCounts counts;
    const std::int64_t tol = std::llround(s_.tolerance_s * s_.sample_rate_hz);
    for (int r : train) {
      const Rec& rec = recs_[r];
      DetectionCounts one;
      Match(rec.changes, TriggersOf(cfg, rec.samples, rec.first, rec.states), tol,
            s_.sample_rate_hz, one, nullptr, nullptr);
      one.minutes = rec.minutes;
      counts.Add(one);
    }
    return counts;
  }

  std::vector<Rec> recs_;
  const DetectorSearch& s_;
  std::vector<Combo> combos_;
  std::vector<std::string> state_names_;
};

Rec ToRec(const pmon::v1::TrialRecord& r, double rate) {
  Rec out;
  out.trial = r.trial();
  out.samples = ToSamples(r.samples());
  for (const auto& l : r.labels()) {
    if (!l.event().empty()) out.changes.push_back({l.index(), l.event()});
  }
  out.first = r.labels_size() > 0 ? r.labels(0).index() : 0;
  out.states = StatesOf(r, rate);
  out.minutes = static_cast<double>(out.samples.size() - out.first) / rate / 60.0;
  return out;
}

}  // namespace

std::vector<int> MatchChanges(std::span<const std::int64_t> changes,
                              std::span<const std::int64_t> triggers, std::int64_t tol) {
  std::vector<int> out(changes.size(), -1);
  std::vector<bool> used(triggers.size(), false);
  for (std::size_t c = 0; c < changes.size(); ++c) {
    for (std::size_t t = 0; t < triggers.size(); ++t) {
      if (used[t] || triggers[t] < changes[c] - tol) continue;
      if (triggers[t] > changes[c] + tol) break;
      used[t] = true;
      out[c] = static_cast<int>(t);
      break;
    }
  }
  return out;
}

double DetectionCounts::F1() const {
  const int denom = labelled + hits + false_alarms;
  return denom > 0 ? 2.0 * hits / denom : 0.0;
}

void DetectionCounts::Add(const DetectionCounts& o) {
  labelled += o.labelled;
  hits += o.hits;
  false_alarms += o.false_alarms;
  false_alarms_before += o.false_alarms_before;
  false_alarms_after += o.false_alarms_after;
  minutes += o.minutes;
}

std::vector<std::int64_t> Triggers(const DetectorConfig& config,
                                   const pmon::v1::TrialRecord& record) {
  return TriggersOf(config, ToSamples(record.samples()),
                    record.labels_size() > 0 ? record.labels(0).index() : 0,
                    StatesOf(record, config.sample_rate_hz));
}

DetectionReport ScoreDetector(const DetectorConfig& config,
                              std::span<const pmon::v1::TrialRecord> records, double tolerance_s) {
  DetectionReport rep;
  const double rate = config.sample_rate_hz;
  const std::int64_t tol = std::llround(tolerance_s * rate);
  for (const auto& r : records) {
    const Rec rec = ToRec(r, rate);
    TrialDetection t;
    t.trial = rec.trial;
    Match(rec.changes, TriggersOf(config, rec.samples, rec.first, rec.states), tol, rate, t.counts, &rep,
          &t.lags_s);
    t.counts.minutes = rec.minutes;
    rep.total.Add(t.counts);
    rep.lags_s.insert(rep.lags_s.end(), t.lags_s.begin(), t.lags_s.end());
    rep.trials.push_back(std::move(t));
  }
  return rep;
}

absl::StatusOr<CalibrationResult> CalibrateDetectorOnRecords(
    std::span<const pmon::v1::TrialRecord> records, const DetectorSearch& search, int folds,
    std::uint64_t seed) {
  if (!(search.sample_rate_hz > 0)) {
    return InvalidField("sample_rate_hz", search.sample_rate_hz, "> 0");
  }
  if (!(search.tolerance_s > 0)) return InvalidField("tolerance_s", search.tolerance_s, "> 0");
  if (records.empty()) return absl::InvalidArgumentError("no continuous records to calibrate on");
  std::vector<Rec> recs;
  int labelled = 0;
  for (const auto& r : records) {
    recs.push_back(ToRec(r, search.sample_rate_hz));
    labelled += static_cast<int>(recs.back().changes.size());
  }
  if (labelled == 0) {
    return absl::InvalidArgumentError("the records hold no labelled changes (labels with events)");
  }
  Search s(std::move(recs), search);
  PMON_RETURN_IF_ERROR(s.Prepare());
  CalibrationResult out;
  std::vector<int> all(records.size());
  for (std::size_t i = 0; i < all.size(); ++i) all[i] = static_cast<int>(i);
  const FoldChoice final_choice = s.Choose(all, &out.candidates);
  out.detector = final_choice.detector;
  out.all_train = final_choice.train;
  if (folds <= 1) {
    out.cross_validated = ScoreDetector(out.detector, records, search.tolerance_s);
    return out;
  }
  std::vector<std::string> trials;
  for (const auto& r : records) trials.push_back(r.trial());
  PMON_ASSIGN_OR_RETURN(std::vector<int> fold, GroupedFolds(trials, folds, seed));
  std::vector<DetectionReport> per_fold;
  std::vector<int> test_fold_of(records.size());
  for (int f = 0; f < folds; ++f) {
    std::vector<int> train;
    std::vector<pmon::v1::TrialRecord> test;
    for (std::size_t i = 0; i < records.size(); ++i) {
      if (fold[i] == f) {
        test.push_back(records[i]);
      } else {
        train.push_back(static_cast<int>(i));
      }
    }
    FoldChoice c = s.Choose(train, nullptr);
    DetectionReport rep = ScoreDetector(c.detector, test, search.tolerance_s);
    out.folds.push_back(c);
    out.cross_validated.total.Add(rep.total);
    for (auto& t : rep.trials) out.cross_validated.trials.push_back(std::move(t));
    for (const auto& [e, k] : rep.per_event) out.cross_validated.per_event[e].Add(k);
    for (const auto& [e, l] : rep.lags_per_event) {
      auto& to = out.cross_validated.lags_per_event[e];
      to.insert(to.end(), l.begin(), l.end());
    }
    out.cross_validated.lags_s.insert(out.cross_validated.lags_s.end(), rep.lags_s.begin(),
                                      rep.lags_s.end());
  }
  return out;
}

std::string DetectorJson(const DetectorConfig& c) {
  nlohmann::json j;
  j["sample_rate_hz"] = c.sample_rate_hz;
  j["delta_t_s"] = c.delta_t_s;
  j["delta_f"] = c.delta_f;
  j["holdoff_samples"] = c.holdoff_samples;
  j["pretrigger_samples"] = c.pretrigger_samples;
  if (c.motion_blank_samples > 0) j["motion_blank_samples"] = c.motion_blank_samples;
  for (const auto& t : c.delta_f_by_state) {
    j["delta_f_by_state"][t.state] = t.delta_f;
    if (t.channel_x >= 0) {
      j["channels_by_state"][t.state] =
          ChannelSetName({t.channel_x, t.channel_y < 0 ? t.channel_x : t.channel_y, false});
    }
  }
  if (c.force_norm) {
    j["force_norm"] = true;
  } else {
    j["channel_x"] = AxisName(c.channel_x);
    j["channel_y"] = AxisName(c.channel_y);
  }
  return j.dump();
}

std::string ChannelSetName(const ChannelSet& c) {
  if (c.force_norm) return "norm";
  return c.x == c.y ? std::string(AxisName(c.x))
                    : std::string(AxisName(c.x)) + "+" + AxisName(c.y);
}

absl::StatusOr<ChannelSet> ParseChannelSet(std::string_view text) {
  if (text == "norm") return ChannelSet{kFx, kFy, true};
  const auto plus = text.find('+');
  const int x = AxisFromName(text.substr(0, plus));
  const int y = plus == std::string_view::npos ? x : AxisFromName(text.substr(plus + 1));
  if (x < 0 || y < 0) {
    return InvalidField("channels", std::string(text),
                        "AXIS, AXIS+AXIS of fx fy fz tx ty tz, or norm (the force norm)");
  }
  return ChannelSet{x, y, false};
}

}  // namespace pmon::eval
