#include <Eigen/Core>
#include <cstddef>
#include <cstdlib>
#include <limits>
#include <string_view>

#include "kernels.h"

#ifdef PMON_HMM_HAVE_AVX2
extern "C" const pmon::hmm::Kernels* pmon_hmm_avx2_kernels_v3();
extern "C" const pmon::hmm::Kernels* pmon_hmm_avx512_kernels_v3();
#endif

namespace pmon::hmm {
namespace kernels_baseline {
#include "kernels_impl.inc"
}  // namespace kernels_baseline

const Kernels& ActiveKernels() {
  static const Kernels* const active = [] {
    static const Kernels baseline{"x86-64-v2", &kernels_baseline::Emission,
                                  &kernels_baseline::Moments, &kernels_baseline::ShiftExp};
#ifdef PMON_HMM_HAVE_AVX2
    // PMON_HMM_ISA caps the choice: "baseline", "avx2" (AVX2+FMA at most), anything else or unset
    // = the best the CPU has.
    const char* env = std::getenv("PMON_HMM_ISA");
    const std::string_view cap = env != nullptr ? std::string_view(env) : std::string_view();
    __builtin_cpu_init();
    const bool avx2 = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
    const bool avx512 = avx2 && __builtin_cpu_supports("avx512f") &&
                        __builtin_cpu_supports("avx512cd") && __builtin_cpu_supports("avx512bw") &&
                        __builtin_cpu_supports("avx512dq") && __builtin_cpu_supports("avx512vl");
    if (cap != "baseline" && cap != "avx2" && avx512) return pmon_hmm_avx512_kernels_v3();
    if (cap != "baseline" && avx2) return pmon_hmm_avx2_kernels_v3();
#endif
    return &baseline;
  }();
  return *active;
}

}  // namespace pmon::hmm
