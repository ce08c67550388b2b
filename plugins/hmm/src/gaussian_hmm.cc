#include "pmon/hmm/gaussian_hmm.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <string>
#include <thread>

#include "kernels.h"
#include "pmon/framework/status.h"

namespace pmon::hmm {
namespace {

constexpr double kLog2Pi = 1.8378770664093454835606594728112;
// A frame normaliser below this is recomputed with a shift that includes the predicted mass
// (see ForwardStep); far above the smallest normal double so the rescaled α̂ stays normal.
constexpr double kMinScale = 1e-280;
// exp(x) overflows above ≈709.78; shifted densities are clamped well below.
constexpr double kMaxExponent = 700.0;
// A covariance is symmetric when |Σ_ij − Σ_ji| ≤ this · max|Σ| (text round-off).
constexpr double kSymmetryTolerance = 1e-9;

// The predict step of the scaled forward recursion, its one home: p = π at t = 0 (prev null),
// else p_j = Σ_i α̂_{t−1}(i)·a_ij (summed in i order, so every caller rounds alike).
void Predict(const GaussianHmm& m, const double* prev, double* p) {
  const int n = static_cast<int>(m.start.size());
  if (prev == nullptr) {
    for (int j = 0; j < n; ++j) p[j] = m.start[j];
    return;
  }
  const Matrix& a = m.transitions;
  for (int j = 0; j < n; ++j) {
    double s = 0.0;
    for (int i = 0; i < n; ++i) s += prev[i] * a(i, j);
    p[j] = s;
  }
}

// One forward step. p: predicted mass (π, or α̂_{t−1}ᵀA), lb: log b_j(x_t). Writes the
// normalised α̂_t into alpha and b̃_t(j) = exp(lb_j − m_t) into b (may alias lb), the normaliser
// c_t = Σ_j p_j b̃_t(j) into *c_out. Returns the shift m_t (the log-likelihood increment is
// m_t + log c_t), −inf when the frame is impossible.
double ForwardStep(const double* p, const double* lb, int n, double* alpha, double* b,
                   double* c_out) {
  double m = kNegInf;
  for (int j = 0; j < n; ++j) {
    if (p[j] > 0.0 && lb[j] > m) m = lb[j];
  }
  if (m == kNegInf) return kNegInf;
  double c = 0.0;
  for (int j = 0; j < n; ++j) {
    const double bj = p[j] > 0.0 ? std::exp(std::min(lb[j] - m, kMaxExponent)) : 0.0;
    b[j] = bj;
    alpha[j] = p[j] * bj;
    c += alpha[j];
  }
  if (!(c >= kMinScale)) {
    // The best-emitting reachable state has almost no predicted mass: shift by max(log p + lb).
    // lb may alias b (already overwritten): recover lb_j = m + log b̃_j for reachable states.
    double m2 = kNegInf;
    for (int j = 0; j < n; ++j) {
      if (p[j] > 0.0 && b[j] > 0.0) m2 = std::max(m2, std::log(p[j]) + m + std::log(b[j]));
    }
    if (m2 == kNegInf) return kNegInf;
    c = 0.0;
    for (int j = 0; j < n; ++j) {
      if (p[j] > 0.0 && b[j] > 0.0) {
        const double lbj = m + std::log(b[j]);
        b[j] = std::exp(std::min(lbj - m2, kMaxExponent));
      } else {
        b[j] = 0.0;
      }
      alpha[j] = p[j] * b[j];
      c += alpha[j];
    }
    m = m2;
    if (!(c > 0.0)) return kNegInf;
  }
  const double inv = 1.0 / c;
  for (int j = 0; j < n; ++j) alpha[j] *= inv;
  *c_out = c;
  return m;
}

std::string Idx(std::string_view field, int i) {
  return std::string(field) + "[" + std::to_string(i) + "]";
}

absl::Status CheckDistribution(std::string_view field, const Eigen::Ref<const Vector>& v) {
  for (int i = 0; i < v.size(); ++i) {
    if (!std::isfinite(v[i]) || v[i] < 0.0) {
      return InvalidField(Idx(field, i), v[i], "finite and >= 0");
    }
  }
  if (std::abs(v.sum() - 1.0) > kStochasticTolerance) {
    return InvalidField(std::string(field) + " (sum)", v.sum(), "sums to 1 within 1e-6");
  }
  return absl::OkStatus();
}

}  // namespace

absl::Status Validate(const GaussianHmm& m) {
  const int n = m.states();
  if (n < 1) return InvalidField("states", n, "states >= 1");
  if (static_cast<int>(m.means.size()) != n) {
    return InvalidField("means (count)", m.means.size(), "one mean per state");
  }
  if (static_cast<int>(m.covariances.size()) != n) {
    return InvalidField("covariances (count)", m.covariances.size(), "one covariance per state");
  }
  const int d = m.dim();
  if (d < 1) return InvalidField("dim", d, "dim >= 1");
  PMON_RETURN_IF_ERROR(CheckDistribution("start", m.start));
  if (m.transitions.rows() != n || m.transitions.cols() != n) {
    return InvalidField(
        "transitions (shape)",
        std::to_string(m.transitions.rows()) + "x" + std::to_string(m.transitions.cols()), "N x N");
  }
  for (int i = 0; i < n; ++i) {
    PMON_RETURN_IF_ERROR(
        CheckDistribution(Idx("transitions", i), m.transitions.row(i).transpose()));
  }
  if (m.has_final()) {
    if (m.final.size() != n) return InvalidField("final (size)", m.final.size(), "N entries");
    for (int i = 0; i < n; ++i) {
      if (!std::isfinite(m.final[i]) || m.final[i] < 0.0) {
        return InvalidField(Idx("final", i), m.final[i], "finite and >= 0");
      }
    }
    if (m.final.sum() <= 0.0) return InvalidField("final (sum)", m.final.sum(), "some entry > 0");
  }
  for (int j = 0; j < n; ++j) {
    if (m.means[j].size() != d)
      return InvalidField(Idx("means", j) + " (size)", m.means[j].size(), "D entries");
    if (!m.means[j].allFinite()) return InvalidField(Idx("means", j), "non-finite", "finite");
    const Matrix& s = m.covariances[j];
    if (s.rows() != d || s.cols() != d) {
      return InvalidField(Idx("covariances", j) + " (shape)",
                          std::to_string(s.rows()) + "x" + std::to_string(s.cols()), "D x D");
    }
    if (!s.allFinite()) return InvalidField(Idx("covariances", j), "non-finite", "finite");
    const double scale = std::max(s.cwiseAbs().maxCoeff(), 1e-300);
    if ((s - s.transpose()).cwiseAbs().maxCoeff() > kSymmetryTolerance * scale) {
      return InvalidField(Idx("covariances", j), "asymmetric", "symmetric");
    }
  }
  return absl::OkStatus();
}

int SequenceSet::max_length() const {
  int m = 0;
  for (int s = 0; s < size(); ++s) m = std::max(m, length(s));
  return m;
}

SequenceSet SequenceSet::FromRowMajor(const std::vector<const double*>& blocks,
                                      const std::vector<int>& lengths, int dim) {
  SequenceSet set;
  int total = 0;
  for (int l : lengths) total += l;
  set.frames.resize(dim, total);
  set.offsets.assign(1, 0);
  int at = 0;
  for (std::size_t s = 0; s < blocks.size(); ++s) {
    set.frames.middleCols(at, lengths[s]) = Eigen::Map<const Matrix>(blocks[s], dim, lengths[s]);
    at += lengths[s];
    set.offsets.push_back(at);
  }
  return set;
}

SequenceSet SequenceSet::Subset(const std::vector<int>& indices) const {
  SequenceSet out;
  int total = 0;
  for (int s : indices) total += length(s);
  out.frames.resize(dim(), total);
  out.offsets.assign(1, 0);
  int at = 0;
  for (int s : indices) {
    out.frames.middleCols(at, length(s)) = frames.middleCols(offsets[s], length(s));
    at += length(s);
    out.offsets.push_back(at);
  }
  return out;
}

absl::StatusOr<CompiledHmm> CompiledHmm::Compile(const GaussianHmm& model) {
  PMON_RETURN_IF_ERROR(Validate(model));
  CompiledHmm c;
  c.n_ = model.states();
  c.d_ = model.dim();
  if (c.n_ > kMaxStates) {
    return absl::OutOfRangeError("states = " + std::to_string(c.n_) +
                                 ". Violated constraint: states <= " + std::to_string(kMaxStates));
  }
  if (c.d_ > kMaxDim) {
    return absl::OutOfRangeError("dim = " + std::to_string(c.d_) +
                                 ". Violated constraint: dim <= " + std::to_string(kMaxDim));
  }
  c.model_ = model;
  const int n = c.n_, d = c.d_;
  c.inv_chol_.resize(n);
  c.inv_chol_mu_.resize(n);
  c.log_norm_.resize(n);
  c.packed_.resize(static_cast<std::size_t>(n) * d * (d + 1) / 2);
  const Matrix eye = Matrix::Identity(d, d);
  for (int j = 0; j < n; ++j) {
    Eigen::LLT<Matrix> llt(model.covariances[j]);
    if (llt.info() != Eigen::Success) {
      return absl::FailedPreconditionError("covariances[" + std::to_string(j) +
                                           "] is not positive definite (Cholesky failed); use a "
                                           "covariance floor, shrinkage or diagonal covariance");
    }
    const Matrix l = llt.matrixL();
    const Vector diag = l.diagonal();
    if (!(diag.minCoeff() > 0.0) || !diag.allFinite()) {
      return absl::FailedPreconditionError("covariances[" + std::to_string(j) +
                                           "] is numerically singular");
    }
    c.inv_chol_[j] = l.triangularView<Eigen::Lower>().solve(eye);
    c.inv_chol_[j].triangularView<Eigen::StrictlyUpper>().setZero();
    c.inv_chol_mu_[j] = c.inv_chol_[j].triangularView<Eigen::Lower>() * model.means[j];
    c.log_norm_[j] = -diag.array().log().sum() - 0.5 * d * kLog2Pi;
    double* p = c.packed_.data() + static_cast<std::size_t>(j) * d * (d + 1) / 2;
    for (int i = 0; i < d; ++i) {
      for (int k = 0; k <= i; ++k) *p++ = c.inv_chol_[j](i, k);
    }
  }
  const int h = d / 2, r = d - h;
  c.split_ = h;
  c.left_.resize(static_cast<Eigen::Index>(n) * d, h);
  c.right_.resize(static_cast<Eigen::Index>(n) * r, r);
  c.left_mu_.resize(static_cast<Eigen::Index>(n) * d);
  c.packed_mu_.resize(static_cast<Eigen::Index>(n) * d);
  const Eigen::Index bottom = static_cast<Eigen::Index>(n) * h;
  for (int j = 0; j < n; ++j) {
    const Matrix& u = c.inv_chol_[j];
    c.left_.middleRows(static_cast<Eigen::Index>(j) * h, h) = u.topLeftCorner(h, h);
    c.left_.middleRows(bottom + static_cast<Eigen::Index>(j) * r, r) = u.bottomLeftCorner(r, h);
    c.right_.middleRows(static_cast<Eigen::Index>(j) * r, r) = u.bottomRightCorner(r, r);
    c.left_mu_.segment(static_cast<Eigen::Index>(j) * h, h) = c.inv_chol_mu_[j].head(h);
    c.left_mu_.segment(bottom + static_cast<Eigen::Index>(j) * r, r) = c.inv_chol_mu_[j].tail(r);
    c.packed_mu_.segment(static_cast<Eigen::Index>(j) * d, d) = c.inv_chol_mu_[j];
  }
  c.log_a_ = model.transitions.array().log();
  c.log_start_ = model.start.array().log();
  c.final_ = model.has_final() ? model.final : Vector::Ones(n);
  c.log_final_ = c.final_.array().log();
  return c;
}

void CompiledHmm::EmissionLogDensities(const Eigen::Ref<const Matrix>& x, Eigen::Ref<Matrix> log_b,
                                       Eigen::Ref<Matrix> work) const {
  const int c = static_cast<int>(x.cols());
  const KernelModel km{n_,
                       d_,
                       split_,
                       left_.data(),
                       right_.data(),
                       left_mu_.data(),
                       log_norm_.data(),
                       packed_.data(),
                       packed_mu_.data()};
  if (x.outerStride() == d_ && work.size() >= static_cast<Eigen::Index>(n_) * d_ * c) {
    ActiveKernels().emission(km, x.data(), c, log_b.data(), static_cast<int>(log_b.outerStride()),
                             work.data());
    return;
  }
  const Matrix xc = x;
  Matrix z(static_cast<Eigen::Index>(n_) * d_, c);
  ActiveKernels().emission(km, xc.data(), c, log_b.data(), static_cast<int>(log_b.outerStride()),
                           z.data());
}

const char* KernelIsa() { return ActiveKernels().isa; }

double CompiledHmm::ScoreFrames(const double* x, int frames, bool complete) const {
  const int n = n_, d = d_;
  const std::size_t tri = static_cast<std::size_t>(d) * (d + 1) / 2;
  alignas(16) double lb[kMaxStates], p[kMaxStates], alpha[kMaxStates], z[kMaxDim];
  double log_lik = 0.0;
  for (int t = 0; t < frames; ++t) {
    const double* xt = x + static_cast<std::ptrdiff_t>(t) * d;
    const Eigen::Map<const Vector> xv(xt, d);
    Predict(model_, t == 0 ? nullptr : alpha, p);
    for (int j = 0; j < n; ++j) {
      if (p[j] <= 0.0) {
        lb[j] = kNegInf;
        continue;
      }
      const double* row = packed_.data() + j * tri;
      const double* um = inv_chol_mu_[j].data();
      for (int i = 0; i < d; ++i) {
        z[i] = Eigen::Map<const Vector>(row, i + 1).dot(xv.head(i + 1)) - um[i];
        row += i + 1;
      }
      lb[j] = log_norm_[j] - 0.5 * Eigen::Map<const Vector>(z, d).squaredNorm();
    }
    double c = 0.0;
    const double m = ForwardStep(p, lb, n, alpha, lb, &c);
    if (m == kNegInf) return kNegInf;
    log_lik += m + std::log(c);
  }
  if (complete && model_.has_final()) {
    double c = 0.0;
    for (int i = 0; i < n; ++i) c += alpha[i] * final_[i];
    if (!(c > 0.0)) return kNegInf;
    log_lik += std::log(c);
  }
  return log_lik;
}

double CompiledHmm::LogForwardReference(const double* x, int frames, bool complete) const {
  const Eigen::Map<const Matrix> xm(x, d_, frames);
  Matrix log_b(n_, frames), work(static_cast<Eigen::Index>(n_) * d_, frames);
  EmissionLogDensities(xm, log_b, work);
  Vector la = log_start_ + log_b.col(0);
  Vector next(n_);
  for (int t = 1; t < frames; ++t) {
    for (int j = 0; j < n_; ++j) {
      double m = kNegInf;
      for (int i = 0; i < n_; ++i) m = std::max(m, la[i] + log_a_(i, j));
      if (m == kNegInf) {
        next[j] = kNegInf;
        continue;
      }
      double s = 0.0;
      for (int i = 0; i < n_; ++i) s += std::exp(la[i] + log_a_(i, j) - m);
      next[j] = m + std::log(s) + log_b(j, t);
    }
    la.swap(next);
  }
  if (complete) la += log_final_;
  const double m = la.maxCoeff();
  if (m == kNegInf) return kNegInf;
  return m + std::log((la.array() - m).exp().sum());
}

double CompiledHmm::ScaledForward(const Eigen::Ref<const Matrix>& log_b) const {
  const int n = n_, frames = static_cast<int>(log_b.cols());
  alignas(16) double p[kMaxStates], alpha[kMaxStates], b[kMaxStates];
  double log_lik = 0.0;
  for (int t = 0; t < frames; ++t) {
    Predict(model_, t == 0 ? nullptr : alpha, p);
    double c = 0.0;
    const double m = ForwardStep(p, log_b.col(t).data(), n, alpha, b, &c);
    if (m == kNegInf) return kNegInf;
    log_lik += m + std::log(c);
  }
  if (model_.has_final()) {
    double c = 0.0;
    for (int i = 0; i < n; ++i) c += alpha[i] * final_[i];
    if (!(c > 0.0)) return kNegInf;
    log_lik += std::log(c);
  }
  return log_lik;
}

double CompiledHmm::ScaledForwardBackward(Eigen::Ref<Matrix> log_b, Eigen::Ref<Matrix> gamma,
                                          Eigen::Ref<Vector> scale,
                                          Eigen::Ref<Matrix> xi_raw) const {
  const int n = n_, frames = static_cast<int>(log_b.cols());
  alignas(16) double p[kMaxStates], beta[kMaxStates], w[kMaxStates];
  const Matrix& a = model_.transitions;
  // Pass 1, all frames at once (vectorised exponentials): gamma(:, t) = exp(lb_t − m_t) with
  // m_t = max_j lb_t(j) over all states, m_t kept in scale[t] until the forward pass replaces it
  // by c_t.
  if (log_b.outerStride() == n && gamma.outerStride() == n) {
    ActiveKernels().shift_exp(n, frames, log_b.data(), gamma.data(), scale.data());
  } else {
    for (int t = 0; t < frames; ++t) {
      const double m = log_b.col(t).maxCoeff();
      scale[t] = m;
      gamma.col(t) = (log_b.col(t).array() - (m == kNegInf ? 0.0 : m)).exp().matrix();
    }
  }
  // Forward: column t of gamma becomes α̂_t, column t of log_b becomes b̃_t, scale[t] = c_t.
  double shift_sum = 0.0;
  for (int t = 0; t < frames; ++t) {
    Predict(model_, t == 0 ? nullptr : gamma.col(t - 1).data(), p);
    double* lbt = log_b.col(t).data();
    double* gt = gamma.col(t).data();  // b̃_t on entry, α̂_t on exit
    double c = 0.0;
    for (int j = 0; j < n; ++j) c += p[j] * gt[j];
    double m = scale[t];
    if (c >= kMinScale) {
      const double inv = 1.0 / c;
      for (int j = 0; j < n; ++j) {
        // b̃ of an unreachable state is 0, as in ForwardStep: the backward pass then never
        // multiplies a growing β of a dead state by a zero a_ij (0·inf).
        lbt[j] = p[j] > 0.0 ? gt[j] : 0.0;
        gt[j] = p[j] * gt[j] * inv;
      }
    } else {
      // Rare: the reachable states emit ≥ ~645 nats below the best unreachable one, or their
      // predicted mass is tiny. Redo the frame with ForwardStep's shift over the reachable states
      // and its fallback (lb_t is still intact).
      m = ForwardStep(p, lbt, n, gt, lbt, &c);
      if (m == kNegInf) return kNegInf;
    }
    scale[t] = c;
    shift_sum += m;
  }
  double log_lik = shift_sum + scale.head(frames).array().log().sum();
  double c_end = 1.0;
  if (model_.has_final()) {
    c_end = 0.0;
    const double* last = gamma.col(frames - 1).data();
    for (int i = 0; i < n; ++i) c_end += last[i] * final_[i];
    if (!(c_end > 0.0)) return kNegInf;
    log_lik += std::log(c_end);
  }
  // Backward: β̂_{T−1} = δ / c_end; γ_t = α̂_t ⊙ β̂_t.
  for (int i = 0; i < n; ++i) beta[i] = final_[i] / c_end;
  {
    double* g = gamma.col(frames - 1).data();
    for (int i = 0; i < n; ++i) g[i] *= beta[i];
  }
  for (int t = frames - 2; t >= 0; --t) {
    const double* bn = log_b.col(t + 1).data();
    const double inv_c = 1.0 / scale[t + 1];
    for (int j = 0; j < n; ++j) w[j] = bn[j] * beta[j] * inv_c;
    double* g = gamma.col(t).data();  // α̂_t
    for (int j = 0; j < n; ++j) {
      for (int i = 0; i < n; ++i) xi_raw(i, j) += g[i] * w[j];
    }
    for (int i = 0; i < n; ++i) {
      double s = 0.0;
      for (int j = 0; j < n; ++j) s += a(i, j) * w[j];
      beta[i] = s;
    }
    for (int i = 0; i < n; ++i) g[i] *= beta[i];
  }
  return log_lik;
}

double CompiledHmm::ForwardBackward(const Eigen::Ref<const Matrix>& log_b, Matrix* gamma) const {
  Matrix lb = log_b;
  gamma->resize(n_, lb.cols());
  Vector scale(lb.cols());
  Matrix xi = Matrix::Zero(n_, n_);
  return ScaledForwardBackward(lb, *gamma, scale, xi);
}

double CompiledHmm::TotalLogLikelihood(const SequenceSet& data, int threads) const {
  if (threads <= 0) threads = std::max(1u, std::thread::hardware_concurrency());
  threads = std::max(1, std::min(threads, data.size()));
  std::vector<double> part(threads, 0.0);
  const int max_len = data.max_length();
  auto run = [&](int k) {
    Matrix log_b(n_, max_len), work(static_cast<Eigen::Index>(n_) * d_, max_len);
    double sum = 0.0;
    for (int s = k; s < data.size(); s += threads) {
      const int len = data.length(s);
      auto lb = log_b.leftCols(len);
      auto wk = work.leftCols(len);
      EmissionLogDensities(data.frames.middleCols(data.offsets[s], len), lb, wk);
      sum += ScaledForward(lb);
    }
    part[k] = sum;
  };
  std::vector<std::thread> pool;
  for (int k = 1; k < threads; ++k) pool.emplace_back(run, k);
  run(0);
  for (auto& th : pool) th.join();
  double total = 0.0;
  for (double v : part) total += v;
  return total;
}

SequenceSet Sample(const GaussianHmm& model, int count, int length, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  const int n = model.states(), d = model.dim();
  std::vector<Matrix> chol(n);
  for (int j = 0; j < n; ++j) chol[j] = Eigen::LLT<Matrix>(model.covariances[j]).matrixL();
  auto draw = [&](const auto& probs) {
    const double u = uniform(rng);
    double acc = 0.0;
    int last = 0;
    for (int j = 0; j < n; ++j) {
      if (probs[j] <= 0.0) continue;
      last = j;
      acc += probs[j];
      if (u < acc) return j;
    }
    return last;
  };
  SequenceSet set;
  set.frames.resize(d, static_cast<Eigen::Index>(count) * length);
  set.offsets.assign(1, 0);
  Vector z(d);
  int col = 0;
  for (int s = 0; s < count; ++s) {
    int state = draw(model.start);
    for (int t = 0; t < length; ++t) {
      if (t > 0) state = draw(model.transitions.row(state));
      for (int i = 0; i < d; ++i) z[i] = normal(rng);
      set.frames.col(col++) = model.means[state] + chol[state] * z;
    }
    set.offsets.push_back(col);
  }
  return set;
}

}  // namespace pmon::hmm
