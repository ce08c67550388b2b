#pragma once
// The dense kernels of a Baum–Welch iteration, compiled three times: for the baseline ISA of the
// build (x86-64-v2: SSE4.2, 2 doubles per instruction, no FMA), for AVX2+FMA (4 doubles per fused
// multiply-add) and for AVX-512 (8), chosen once at run time from the CPU (ActiveKernels). All are
// the same source (kernels_impl.inc). The AVX2 and AVX-512 copies live in their own shared
// libraries built with hidden visibility (pmon_hmm_avx2, pmon_hmm_avx512), so their Eigen template
// instances can never be merged with the baseline ones by the linker; only one C symbol is
// exported from each, pmon_hmm_<isa>_kernels_v<N>. N is bumped whenever Kernels or KernelModel
// change, so a stale kernel library beside a rebuilt core fails to load (undefined symbol) instead
// of being called with the wrong layout.
//
// Layouts: x is D × c column-major (a frame per column), log_b and gamma are N × c with leading
// dimension ld.
//
// The emission is two dense products over all states at once, in the transposed orientation
// (frames are the long side of the micro-kernel): with H = ⌊D/2⌋ and each L_j⁻¹ split as
// [[A_j, 0], [B_j, C_j]] (A_j H × H, C_j (D−H) × (D−H)), zᵀ = x_{0:H}ᵀ·[A; B]ᵀ + x_{H:D}ᵀ·Cᵀ −
// (L⁻¹μ)ᵀ with the A_j, B_j, C_j of all states stacked. That skips the upper-right zero block of
// every factor (¾ of the multiply–adds of a full stacked N·D × D product) while keeping two large
// GEMMs, and the squared norms then run down contiguous columns. The second moments of all states
// are one product k·xᵀ (N·D × D). That is the Eigen path of the baseline and AVX2 builds; the
// AVX-512 build replaces both with its own intrinsics kernels (frames in the vector lanes for the
// emission, register tiles on the lower triangle for the moments; kernels_impl.inc), so `second`
// is only guaranteed in its lower triangle. Measured on this machine (docs/hmm.md).
// Threading: pure functions of their arguments. Allocation: none beyond Eigen's blocking workspace
// for products (per call, not per frame).

namespace pmon::hmm {

struct KernelModel {
  int states = 0, dim = 0;
  int split = 0;  // H = ⌊D/2⌋
  // N·D × H: rows j·H… are A_j (the first H rows of L_j⁻¹, first H columns), rows N·H + j·(D−H)…
  // are B_j (its last D−H rows, first H columns).
  const double* left = nullptr;
  // N·(D−H) × (D−H): rows j·(D−H)… are C_j (last D−H rows and columns of L_j⁻¹).
  const double* right = nullptr;
  const double* inv_chol_mu = nullptr;  // N·D: L_j⁻¹μ_j, rows in the order of `left`
  const double* log_norm = nullptr;     // N
  // The same factors row-packed per state (row i of L_j⁻¹ has i+1 entries, state j at
  // j·D(D+1)/2) and L_j⁻¹μ_j in natural order (N·D): the AVX-512 emission kernel's layout.
  const double* packed = nullptr;
  const double* packed_mu = nullptr;
};

struct Kernels {
  const char* isa;  // "x86-64-v2", "avx2+fma" or "avx512"
  // log_b(j, t) = log_norm[j] − ½‖L_j⁻¹x_t − L_j⁻¹μ_j‖² for the c columns of x (D × c,
  // contiguous); work holds N·D·c doubles.
  void (*emission)(const KernelModel& m, const double* x, int c, double* log_b, int ld_log_b,
                   double* work);
  // first (D × N) += x·γᵀ; second (N·D × D; rows j·D… are state j's D × D block) +=
  // diag(γ_j)-weighted x·xᵀ per state — at least its lower triangle: the AVX-512 build leaves
  // parts of the strict upper triangle untouched, so callers read the lower one; work is N·D × c.
  void (*moments)(int states, int dim, const double* x, int c, const double* gamma, int ld_gamma,
                  double* first, double* second, double* work);
  // For each of the c columns of the contiguous N × c block log_b: shift[t] = max_j log_b(j, t)
  // and out(j, t) = exp(log_b(j, t) − shift[t]) (Eigen's vectorised exponential, within a few ulp
  // of std::exp); out is N × c contiguous too. Entries are finite or −inf.
  void (*shift_exp)(int states, int c, const double* log_b, double* out, double* shift);
};

// AVX-512 (F, CD, BW, DQ, VL) when the CPU has it, else AVX2+FMA when it has both, else the
// baseline; PMON_HMM_ISA=avx2 caps the choice at AVX2+FMA, PMON_HMM_ISA=baseline at the baseline.
const Kernels& ActiveKernels();

}  // namespace pmon::hmm
