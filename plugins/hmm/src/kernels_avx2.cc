// The AVX2+FMA build of the Baum–Welch kernels (kernels.h); compiled with -mavx2 -mfma into the
// hidden-visibility shared library pmon_hmm_avx2. Called only after the CPU was checked.
#include <Eigen/Core>
#include <cstddef>
#include <limits>

#include "kernels.h"

namespace pmon::hmm::kernels_avx2 {
#include "kernels_impl.inc"
}  // namespace pmon::hmm::kernels_avx2

extern "C" __attribute__((visibility("default"))) const pmon::hmm::Kernels*
pmon_hmm_avx2_kernels_v3() {
  static const pmon::hmm::Kernels k{"avx2+fma", &pmon::hmm::kernels_avx2::Emission,
                                    &pmon::hmm::kernels_avx2::Moments,
                                    &pmon::hmm::kernels_avx2::ShiftExp};
  return &k;
}
