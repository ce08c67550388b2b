#include "pmon/hmm/baum_welch.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <functional>
#include <mutex>
#include <thread>

#include "kernels.h"
#include "pmon/framework/status.h"

namespace pmon::hmm {
namespace {

// Columns per emission/statistics chunk: D × 512 doubles (120 kB at D = 30) stays in L2.
constexpr int kChunk = 512;
// A state whose expected occupancy Σγ is below this keeps its previous mean and covariance: with
// fewer than ~1e-8 expected frames the re-estimate is 0/0 noise.
constexpr double kMinOccupancy = 1e-8;

double NowMs() {
  return std::chrono::duration<double, std::milli>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

}  // namespace

absl::Status Validate(const TrainOptions& o) {
  if (!(o.shrinkage >= 0.0 && o.shrinkage <= 1.0)) {
    return InvalidField("shrinkage", o.shrinkage, "0 <= shrinkage <= 1");
  }
  if (!(o.prior_frames >= 0.0) || !std::isfinite(o.prior_frames)) {
    return InvalidField("prior_frames", o.prior_frames, "finite and >= 0");
  }
  if (!(o.covariance_floor >= 0.0) || !std::isfinite(o.covariance_floor)) {
    return InvalidField("covariance_floor", o.covariance_floor, "finite and >= 0");
  }
  if (o.max_iterations < 1) return InvalidField("max_iterations", o.max_iterations, ">= 1");
  if (!(o.tolerance >= 0.0) || !std::isfinite(o.tolerance)) {
    return InvalidField("tolerance", o.tolerance, "finite and >= 0");
  }
  if (o.threads < 0 || o.threads > 256)
    return InvalidField("threads", o.threads, "0 <= threads <= 256");
  return absl::OkStatus();
}

void Regularize(const TrainOptions& o, Matrix& cov) {
  if (o.covariance == CovarianceKind::kDiagonal) {
    cov = Matrix(cov.diagonal().asDiagonal());
  } else if (o.shrinkage > 0.0) {
    const Vector diag = cov.diagonal();
    cov *= (1.0 - o.shrinkage);
    cov.diagonal() = diag;
  }
  if (o.covariance_floor > 0.0) cov.diagonal().array() += o.covariance_floor;
}

std::string TrainSummary::BriefReport() const {
  char buf[160];
  std::snprintf(buf, sizeof(buf), "%zu iterations, log-likelihood %.6g, %s", iterations.size(),
                final_log_likelihood, converged ? "converged" : "stopped at max_iterations");
  return buf;
}

struct BaumWelch::Impl {
  struct Block {
    int seq_begin = 0, seq_end = 0, frame_begin = 0, frame_end = 0;
    Matrix log_b, gamma, work, weighted;
    Vector scale;
    // Statistics of this block.
    Vector occupancy, start, end;
    Matrix first;        // D × N: Σ γ_j x
    Matrix second_all;   // N·D × D, rows j·D…: Σ γ_j x xᵀ
    Matrix second_diag;  // D × N: Σ γ_j x², diagonal covariance only
    Matrix xi_raw;
    double log_lik = 0.0;
    int impossible = 0;
  };

  Matrix x;  // centred frames
  Vector mean;
  Matrix pooled;  // covariance of all frames (with prior_frames > 0)
  std::vector<int> offsets;
  int dim = 0, total = 0, max_len = 0;
  int states = -1;
  std::vector<Block> blocks;

  int num_sequences() const { return static_cast<int>(offsets.size()) - 1; }

  void Allocate(int n, bool diagonal) {
    if (n == states) return;
    states = n;
    for (Block& b : blocks) {
      const int nf = b.frame_end - b.frame_begin;
      b.log_b.resize(n, nf);
      b.gamma.resize(n, nf);
      b.work.resize(static_cast<Eigen::Index>(n) * dim, std::min(kChunk, std::max(nf, 1)));
      b.weighted.resize(dim, std::min(kChunk, std::max(nf, 1)));
      b.scale.resize(max_len);
      b.occupancy.resize(n);
      b.start.resize(n);
      b.end.resize(n);
      b.first.resize(dim, n);
      b.second_all.resize(static_cast<Eigen::Index>(n) * dim, dim);
      b.second_diag.resize(dim, n);
      b.xi_raw.resize(n, n);
    }
    (void)diagonal;
  }

  // E-step of one block: emissions, forward–backward, and (when `stats`) the statistics.
  void RunBlock(Block& b, const CompiledHmm& model, bool stats, bool diagonal) {
    const int n = model.states();
    b.log_lik = 0.0;
    b.impossible = 0;
    for (int f = b.frame_begin; f < b.frame_end; f += kChunk) {
      const int c = std::min(kChunk, b.frame_end - f);
      model.EmissionLogDensities(x.middleCols(f, c), b.log_b.middleCols(f - b.frame_begin, c),
                                 b.work.leftCols(c));
    }
    if (!stats) {
      for (int s = b.seq_begin; s < b.seq_end; ++s) {
        const int len = offsets[s + 1] - offsets[s];
        if (len == 0) continue;
        const double ll = model.ScaledForward(b.log_b.middleCols(offsets[s] - b.frame_begin, len));
        if (ll == kNegInf)
          ++b.impossible;
        else
          b.log_lik += ll;
      }
      return;
    }
    b.xi_raw.setZero();
    b.start.setZero();
    b.end.setZero();
    for (int s = b.seq_begin; s < b.seq_end; ++s) {
      const int len = offsets[s + 1] - offsets[s];
      if (len == 0) continue;
      const int at = offsets[s] - b.frame_begin;
      auto gamma = b.gamma.middleCols(at, len);
      const double ll = model.ScaledForwardBackward(b.log_b.middleCols(at, len), gamma,
                                                    b.scale.head(len), b.xi_raw);
      if (ll == kNegInf) {
        ++b.impossible;
        gamma.setZero();
        continue;
      }
      b.log_lik += ll;
      b.start += gamma.col(0);
      b.end += gamma.col(len - 1);
    }
    b.occupancy = b.gamma.rowwise().sum();
    b.first.setZero();
    if (diagonal)
      b.second_diag.setZero();
    else
      b.second_all.setZero();
    for (int f = b.frame_begin; f < b.frame_end; f += kChunk) {
      const int c = std::min(kChunk, b.frame_end - f);
      const auto xc = x.middleCols(f, c);
      const auto g = b.gamma.middleCols(f - b.frame_begin, c);
      if (diagonal) {
        b.first.noalias() += xc * g.transpose();
        b.weighted.leftCols(c) = xc.array().square();
        b.second_diag.noalias() += b.weighted.leftCols(c) * g.transpose();
        continue;
      }
      ActiveKernels().moments(n, dim, xc.data(), c, g.data(), n, b.first.data(),
                              b.second_all.data(), b.work.data());
    }
  }

  // Runs fn(block) for every block: block 0 on the calling thread, the others on persistent
  // workers (started on first use, one per block, joined by ~Impl), so an iteration costs two
  // condition-variable hand-offs rather than thread creations.
  void ForEachBlock(const std::function<void(Block&)>& fn) {
    if (blocks.size() == 1) {
      fn(blocks[0]);
      return;
    }
    if (workers.empty()) {
      for (std::size_t k = 1; k < blocks.size(); ++k) workers.emplace_back(&Impl::Work, this, k);
    }
    {
      std::lock_guard<std::mutex> lock(mu);
      job = &fn;
      pending = static_cast<int>(blocks.size()) - 1;
      ++generation;
    }
    start.notify_all();
    fn(blocks[0]);
    std::unique_lock<std::mutex> lock(mu);
    done.wait(lock, [&] { return pending == 0; });
    job = nullptr;
  }

  void Work(std::size_t k) {
    std::uint64_t seen = 0;
    for (;;) {
      const std::function<void(Block&)>* fn;
      {
        std::unique_lock<std::mutex> lock(mu);
        start.wait(lock, [&] { return stop || generation != seen; });
        if (stop) return;
        seen = generation;
        fn = job;
      }
      (*fn)(blocks[k]);
      std::lock_guard<std::mutex> lock(mu);
      if (--pending == 0) done.notify_one();
    }
  }

  ~Impl() {
    {
      std::lock_guard<std::mutex> lock(mu);
      stop = true;
    }
    start.notify_all();
    for (std::thread& t : workers) t.join();
  }

  std::vector<std::thread> workers;
  std::mutex mu;
  std::condition_variable start, done;
  const std::function<void(Block&)>* job = nullptr;
  std::uint64_t generation = 0;
  int pending = 0;
  bool stop = false;
};

BaumWelch::BaumWelch(BaumWelch&&) noexcept = default;
BaumWelch& BaumWelch::operator=(BaumWelch&&) noexcept = default;
BaumWelch::~BaumWelch() = default;

absl::StatusOr<BaumWelch> BaumWelch::Create(const SequenceSet& data, int dim,
                                            const TrainOptions& options) {
  PMON_RETURN_IF_ERROR(Validate(options));
  if (data.size() < 1) return InvalidField("sequences", 0, "at least one sequence");
  if (data.dim() != dim)
    return InvalidField("dim", data.dim(), "equal to the model's dim " + std::to_string(dim));
  if (data.total_frames() < 1) return InvalidField("frames", 0, "at least one frame");
  if (!data.frames.allFinite()) {
    for (Eigen::Index c = 0; c < data.frames.cols(); ++c) {
      if (!data.frames.col(c).allFinite())
        return InvalidField("frame " + std::to_string(c), "non-finite", "finite values");
    }
  }
  BaumWelch bw;
  bw.options_ = options;
  bw.impl_ = std::make_unique<Impl>();
  Impl& im = *bw.impl_;
  im.dim = dim;
  im.total = data.total_frames();
  im.max_len = data.max_length();
  im.offsets = data.offsets;
  im.mean = data.frames.rowwise().mean();
  im.x = data.frames.colwise() - im.mean;
  if (options.prior_frames > 0.0) {
    im.pooled = Matrix::Zero(dim, dim);
    im.pooled.selfadjointView<Eigen::Lower>().rankUpdate(im.x, 1.0 / im.total);
    im.pooled.triangularView<Eigen::StrictlyUpper>() = im.pooled.transpose();
    if (options.covariance == CovarianceKind::kDiagonal) {
      im.pooled = Matrix(im.pooled.diagonal().asDiagonal());
    }
  }
  int threads = options.threads == 0
                    ? static_cast<int>(std::max(1u, std::thread::hardware_concurrency()))
                    : options.threads;
  threads = std::max(1, std::min(threads, data.size()));
  // Contiguous blocks of sequences with about total/threads frames each.
  int s = 0;
  for (int k = 0; k < threads && s < data.size(); ++k) {
    Impl::Block b;
    b.seq_begin = s;
    b.frame_begin = data.offsets[s];
    const double target = static_cast<double>(im.total) * (k + 1) / threads;
    ++s;  // at least one sequence per block
    while (s < data.size() && (k == threads - 1 || data.offsets[s + 1] <= target)) ++s;
    b.seq_end = s;
    b.frame_end = data.offsets[s];
    im.blocks.push_back(std::move(b));
  }
  return bw;
}

absl::StatusOr<IterationReport> BaumWelch::Step(GaussianHmm& model) {
  const double t0 = NowMs();
  Impl& im = *impl_;
  if (model.dim() != im.dim)
    return InvalidField("model.dim", model.dim(), "equal to the data's dim");
  GaussianHmm shifted = model;
  for (Vector& mu : shifted.means) mu -= im.mean;
  PMON_ASSIGN_OR_RETURN(CompiledHmm compiled, CompiledHmm::Compile(shifted));
  const int n = model.states(), d = im.dim;
  const bool diagonal = options_.covariance == CovarianceKind::kDiagonal;
  im.Allocate(n, diagonal);
  im.ForEachBlock([&](Impl::Block& b) { im.RunBlock(b, compiled, true, diagonal); });

  IterationReport report;
  Vector occ = Vector::Zero(n), start = Vector::Zero(n), end = Vector::Zero(n);
  Matrix first = Matrix::Zero(d, n), xi = Matrix::Zero(n, n), second_diag;
  std::vector<Matrix> second;
  if (diagonal)
    second_diag = Matrix::Zero(d, n);
  else
    second.assign(n, Matrix::Zero(d, d));
  double ll = 0.0;
  for (const Impl::Block& b : im.blocks) {
    ll += b.log_lik;
    report.impossible_sequences += b.impossible;
    occ += b.occupancy;
    start += b.start;
    end += b.end;
    first += b.first;
    xi += b.xi_raw;
    if (diagonal)
      second_diag += b.second_diag;
    else
      for (int j = 0; j < n; ++j) second[j] += b.second_all.middleRows(j * d, d);
  }
  if (report.impossible_sequences == im.num_sequences()) {
    return absl::FailedPreconditionError(
        "every training sequence has zero likelihood under the model");
  }
  xi = xi.cwiseProduct(model.transitions);

  GaussianHmm next = model;
  if (options_.update_start && start.sum() > 0.0) next.start = start / start.sum();
  if (options_.update_transitions) {
    for (int i = 0; i < n; ++i) {
      const double row = xi.row(i).sum();
      if (row > 0.0) next.transitions.row(i) = xi.row(i) / row;
    }
  }
  if (model.has_final() && options_.update_final && end.sum() > 0.0) {
    next.final = end / end.sum();
  }
  // Maximum-likelihood means and covariances first; then the prior toward the pooled covariance,
  // shrinkage and the floor.
  std::vector<Matrix> covs(n);
  std::vector<Vector> mus(n);
  for (int j = 0; j < n; ++j) {
    if (occ[j] < kMinOccupancy) continue;
    mus[j] = first.col(j) / occ[j];
    if (!options_.update_covariances) continue;
    if (diagonal) {
      covs[j] = Matrix((second_diag.col(j) / occ[j] - mus[j].cwiseAbs2()).asDiagonal());
    } else {
      // The moments kernel guarantees the lower triangle only (kernels.h).
      covs[j] = second[j].selfadjointView<Eigen::Lower>();
      covs[j] /= occ[j];
      covs[j].noalias() -= mus[j] * mus[j].transpose();
    }
  }
  for (int j = 0; j < n; ++j) {
    if (occ[j] < kMinOccupancy) continue;
    if (options_.update_covariances) {
      Matrix& cov = covs[j];
      if (options_.prior_frames > 0.0) {
        cov = (occ[j] * cov + options_.prior_frames * im.pooled) / (occ[j] + options_.prior_frames);
      }
      Regularize(options_, cov);
      Eigen::LLT<Matrix> llt(cov);
      if (llt.info() != Eigen::Success || !(llt.matrixLLT().diagonal().minCoeff() > 0.0)) {
        return absl::FailedPreconditionError(
            "state " + std::to_string(j) + ": the re-estimated covariance (from " +
            std::to_string(occ[j]) + " expected frames, D = " + std::to_string(d) +
            ") is not positive definite; use a covariance floor, shrinkage, a prior or diagonal "
            "covariance");
      }
      next.covariances[j] = std::move(cov);
    }
    if (options_.update_means) next.means[j] = mus[j] + im.mean;
  }
  model = std::move(next);
  report.log_likelihood = ll;
  report.milliseconds = NowMs() - t0;
  return report;
}

absl::StatusOr<double> BaumWelch::LogLikelihood(const GaussianHmm& model) {
  Impl& im = *impl_;
  GaussianHmm shifted = model;
  for (Vector& mu : shifted.means) mu -= im.mean;
  PMON_ASSIGN_OR_RETURN(CompiledHmm compiled, CompiledHmm::Compile(shifted));
  im.Allocate(model.states(), false);
  im.ForEachBlock([&](Impl::Block& b) { im.RunBlock(b, compiled, false, false); });
  double ll = 0.0;
  for (const Impl::Block& b : im.blocks) {
    if (b.impossible > 0) return kNegInf;
    ll += b.log_lik;
  }
  return ll;
}

absl::StatusOr<TrainSummary> BaumWelch::Fit(
    GaussianHmm& model, const std::function<void(const IterationReport&)>& on_iteration) {
  TrainSummary summary;
  double previous = kNegInf;
  for (int k = 1; k <= options_.max_iterations; ++k) {
    auto r = Step(model);
    if (!r.ok()) {
      return absl::Status(r.status().code(), "Baum-Welch iteration " + std::to_string(k) + ": " +
                                                 std::string(r.status().message()));
    }
    r->iteration = k;
    summary.iterations.push_back(*r);
    if (on_iteration) on_iteration(*r);
    if (options_.tolerance > 0.0 && k > 1 && std::isfinite(previous) &&
        std::abs(r->log_likelihood - previous) <= options_.tolerance * std::abs(previous)) {
      summary.converged = true;
      break;
    }
    previous = r->log_likelihood;
  }
  PMON_ASSIGN_OR_RETURN(summary.final_log_likelihood, LogLikelihood(model));
  return summary;
}

}  // namespace pmon::hmm
