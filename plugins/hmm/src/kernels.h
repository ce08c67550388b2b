#pragma once
// The dense kernels of a Baum–Welch iteration, compiled three times: for the baseline ISA of the
// build (x86-64-v2: SSE4.2, 2 doubles per instruction, no FMA), for AVX2+FMA (4 doubles per fused
// multiply-add) and for AVX-512 (8), chosen once at run time from the CPU (ActiveKernels). All are
// the same Eigen source (kernels_impl.inc). The AVX2 and AVX-512 copies live in their own shared
// libraries built with hidden visibility (pmon_hmm_avx2, pmon_hmm_avx512), so their Eigen template
// instances can never be merged with the baseline ones by the linker; only one C symbol is
// exported from each.
//
// Layouts: x is D × c column-major (a frame per column), log_b and gamma are N × c with leading
// dimension ld.
//
// The two heavy kernels are one dense matrix product each over all states at once (the N inverse
// Cholesky factors stacked into one N·D × D matrix; the second moments of all states as one D × N·D
// product), not N triangular ones: that doubles the multiply–adds (the factors' upper triangles
// are zeros) but packs the frames once and keeps Eigen's GEMM kernel on its full-width path, and
// measured faster on this machine (docs/hmm.md).
// Threading: pure functions of their arguments. Allocation: none beyond Eigen's blocking
// workspace for products (per call, not per frame).

namespace pmon::hmm {

struct KernelModel {
  int states = 0, dim = 0;
  const double* stacked_inv_chol = nullptr;     // N·D × D: the L_j⁻¹ one under the other
  const double* stacked_inv_chol_mu = nullptr;  // N·D: the L_j⁻¹μ_j one under the other
  const double* log_norm = nullptr;             // N
};

struct Kernels {
  const char* isa;  // "x86-64-v2", "avx2+fma" or "avx512"
  // log_b(j, t) = log_norm[j] − ½‖L_j⁻¹x_t − L_j⁻¹μ_j‖² for the c columns of x; work is N·D × c.
  void (*emission)(const KernelModel& m, const double* x, int c, double* log_b, int ld_log_b,
                   double* work);
  // first (D × N) += x·γᵀ; second (N·D × D; rows j·D… are state j's D × D block) +=
  // diag(γ_j)-weighted x·xᵀ per state; work is N·D × c.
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
