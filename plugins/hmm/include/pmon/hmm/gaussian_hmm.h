#pragma once
// Hidden Markov models with Gaussian emissions (Rabiner 1989; Hovland & McCarragher 1998, §3).
//
// A model λ = (π, A, δ, {μ_j, Σ_j}) over N hidden states and D-dimensional observations:
//   π      start distribution (N)
//   A      transitions, row-stochastic (N×N). The zero pattern of A is the topology: a zero stays
//          exactly zero through training (Baum–Welch multiplies by a_ij).
//   δ      optional terminal weights (N): P(Y|λ) = Σ_i α_T(i) δ_i. Empty = any state may end
//          (δ ≡ 1). The paper's "must end in q6 or q7" is δ = [0 0 0 0 0 δ1 1−δ1].
//   μ_j, Σ_j  one Gaussian per state, b_j(x) = N(x; μ_j, Σ_j), Σ_j symmetric positive definite.
//
// Layout: observations are columns. A set of sequences is one D × ΣT column-major matrix with
// the frames of each sequence contiguous and in time order (SequenceSet). A row-major T × D
// feature block (the framework's FeatureView) is the same memory as a column-major D × T matrix,
// so it is used without a copy.
//
// Numerics: all likelihoods are natural logs. Emission log-densities come from a Cholesky factor
// Σ = L Lᵀ: log b_j(x) = −½‖L⁻¹(x−μ)‖² − Σ log L_ii − (D/2) log 2π, evaluated for many frames as
// one triangular matrix product per state. The forward recursion here is in the log domain with a
// per-frame log scale: α_t is kept as (log s_t, α̂_t) with α̂_t normalised to sum 1, which is
// exactly log α_t = log s_t + log α̂_t, never under- or overflows (the emission terms are shifted
// by their maximum before exponentiation; an underflowing normaliser falls back to a shift that
// includes the predicted mass), and costs N exponentials per frame instead of N² (pure
// log-sum-exp). LogForwardReference is the textbook pure log-sum-exp recursion, kept as the
// reference the fast one is tested against.
//
// Threading: GaussianHmm is a plain value. CompiledHmm is immutable after Compile and safe to
// share between threads; every scoring call takes its scratch from the caller.
// Allocation: Compile allocates; ScoreFrames allocates nothing (stack scratch, bounded by
// kMaxStates and kMaxDim, checked by Compile).

#include <Eigen/Core>
#include <cstdint>
#include <limits>
#include <random>
#include <vector>

#include "absl/status/statusor.h"

namespace pmon::hmm {

using Matrix = Eigen::MatrixXd;
using Vector = Eigen::VectorXd;

inline constexpr double kNegInf = -std::numeric_limits<double>::infinity();
// Bounds of the allocation-free scoring path (its scratch lives on the stack).
inline constexpr int kMaxStates = 64;
inline constexpr int kMaxDim = 512;
// A row of A, π and δ must sum to 1 within this (they are written as decimal text in JSON).
inline constexpr double kStochasticTolerance = 1e-6;

struct GaussianHmm {
  Vector start;                     // π, N
  Matrix transitions;               // A, N × N
  Vector final;                     // δ, N, or empty
  std::vector<Vector> means;        // N of D
  std::vector<Matrix> covariances;  // N of D × D

  int states() const { return static_cast<int>(start.size()); }
  int dim() const { return means.empty() ? 0 : static_cast<int>(means[0].size()); }
  bool has_final() const { return final.size() > 0; }
};

// Sizes agree, entries finite, π/rows of A non-negative and summing to 1, δ non-negative and not
// all zero, covariances symmetric positive definite. INVALID_ARGUMENT naming the field
// (e.g. "transitions[2]", "covariances[4]").
absl::Status Validate(const GaussianHmm& model);

// D × ΣT frames plus the offsets of each sequence.
struct SequenceSet {
  Matrix frames;                // D × total
  std::vector<int> offsets{0};  // size() + 1 entries

  int dim() const { return static_cast<int>(frames.rows()); }
  int size() const { return static_cast<int>(offsets.size()) - 1; }
  int total_frames() const { return offsets.back(); }
  int length(int s) const { return offsets[s + 1] - offsets[s]; }
  int max_length() const;
  // Builds from row-major T_s × D blocks.
  static SequenceSet FromRowMajor(const std::vector<const double*>& blocks,
                                  const std::vector<int>& lengths, int dim);
  // A subset, in the given order.
  SequenceSet Subset(const std::vector<int>& indices) const;
};

// The scoring form of a model: Cholesky factors, log constants, log transitions.
class CompiledHmm {
 public:
  // FAILED_PRECONDITION naming the state when a covariance is not positive definite;
  // INVALID_ARGUMENT from Validate; OUT_OF_RANGE when N > kMaxStates or D > kMaxDim.
  static absl::StatusOr<CompiledHmm> Compile(const GaussianHmm& model);

  int states() const { return n_; }
  int dim() const { return d_; }
  const GaussianHmm& model() const { return model_; }

  // log b_j(x_t) for the columns of `x` (D × n) into `log_b` (N × n). `work` is N·D × n scratch
  // (a smaller one, or a strided x, costs a copy).
  void EmissionLogDensities(const Eigen::Ref<const Matrix>& x, Eigen::Ref<Matrix> log_b,
                            Eigen::Ref<Matrix> work) const;

  // log P(x_0 … x_{t−1} | λ) for a row-major T × D block, using the first `frames` frames
  // (1 ≤ frames ≤ T). With `complete` the terminal weights apply (the sequence ended); an
  // anytime score of a prefix passes complete = false (the sequence goes on). Allocation-free
  // and thread-safe. Returns −inf when the sequence is impossible under the model.
  double ScoreFrames(const double* row_major, int frames, bool complete) const;

  // Pure log-sum-exp forward over the same input (reference implementation, allocates).
  double LogForwardReference(const double* row_major, int frames, bool complete) const;

  // Forward–backward on precomputed emission log-densities (N × T). Fills gamma (N × T,
  // posteriors of each state per frame); returns log P(Y|λ). Allocates; for tests and tools.
  double ForwardBackward(const Eigen::Ref<const Matrix>& log_b, Matrix* gamma) const;

  // Σ over sequences of log P(Y_s|λ) (forward with scaling, multi-threaded over sequences when
  // threads > 1; 0 = hardware concurrency).
  double TotalLogLikelihood(const SequenceSet& data, int threads = 1) const;

  // Scaled forward–backward for one sequence on emission log-densities log_b (N × T), which it
  // overwrites with the shifted densities b̃_t(j) = b_j(x_t)/exp(m_t). Writes γ into gamma (N × T),
  // the per-frame normalisers into scale (T), and adds Σ_t α̂_t w_{t+1}ᵀ into xi_raw (N × N), where
  // w_{t+1}(j) = b̃_{t+1}(j) β̂_{t+1}(j) / c_{t+1}; the expected transition counts are
  // xi_raw ⊙ A (the caller multiplies once, after summing over sequences). Returns log P(Y|λ);
  // −inf if the sequence is impossible (then gamma and xi_raw are not usable / untouched).
  // Allocation-free.
  double ScaledForwardBackward(Eigen::Ref<Matrix> log_b, Eigen::Ref<Matrix> gamma,
                               Eigen::Ref<Vector> scale, Eigen::Ref<Matrix> xi_raw) const;
  // Scaled forward only: log P(Y|λ) from emission log-densities (N × T). Allocation-free.
  double ScaledForward(const Eigen::Ref<const Matrix>& log_b) const;

 private:
  CompiledHmm() = default;
  GaussianHmm model_;
  int n_ = 0, d_ = 0;
  std::vector<Matrix> inv_chol_;     // L_j⁻¹, lower triangular
  std::vector<Vector> inv_chol_mu_;  // L_j⁻¹ μ_j
  std::vector<double> packed_;       // per state: L_j⁻¹ rows packed (row i has i+1 entries)
  int split_ = 0;                    // the emission kernel's layout (src/kernels.h)
  Matrix left_, right_;              // N·D × H and N·(D−H) × (D−H) blocks of the L_j⁻¹
  Vector left_mu_;                   // N·D: the L_j⁻¹μ_j in the row order of left_
  Vector packed_mu_;                 // N·D: the L_j⁻¹μ_j one after the other
  Vector log_norm_;                  // −Σ log L_ii − (D/2) log 2π, per state
  Matrix log_a_;                     // log A (−inf where a_ij = 0)
  Vector log_start_, log_final_;     // log π, log δ (0 when no δ)
  Vector final_;                     // δ, or ones
};

// The instruction set the Baum–Welch kernels run with: "avx2+fma" when the CPU has it (and the
// environment does not set PMON_HMM_ISA=baseline), else "x86-64-v2" (the build's baseline).
const char* KernelIsa();

// Draws `count` sequences of `length` frames (seeded, deterministic for a given standard
// library). The terminal weights are not enforced by sampling (lengths are fixed).
SequenceSet Sample(const GaussianHmm& model, int count, int length, std::uint64_t seed);

}  // namespace pmon::hmm
