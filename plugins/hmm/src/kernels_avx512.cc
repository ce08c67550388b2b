// The AVX-512 build of the Baum–Welch kernels (kernels.h): AVX-512 F/CD/BW/DQ/VL + AVX2 + FMA
// (the x86-64-v4 set), 8 doubles per fused multiply-add, in the hidden-visibility shared library
// pmon_hmm_avx512. Called only after the CPU was checked.
#include <immintrin.h>

#include <Eigen/Core>
#include <algorithm>
#include <cstddef>
#include <limits>

#include "kernels.h"

namespace pmon::hmm::kernels_avx512 {
#include "kernels_impl.inc"
}  // namespace pmon::hmm::kernels_avx512

extern "C" __attribute__((visibility("default"))) const pmon::hmm::Kernels*
pmon_hmm_avx512_kernels_v3() {
  static const pmon::hmm::Kernels k{"avx512", &pmon::hmm::kernels_avx512::Emission,
                                    &pmon::hmm::kernels_avx512::Moments,
                                    &pmon::hmm::kernels_avx512::ShiftExp};
  return &k;
}
