// Included inside a namespace by kernels_baseline.cc, kernels_avx2.cc and kernels_avx512.cc (see
// kernels.h).

#if defined(__AVX512F__)
// Emission for B blocks of 8 frames starting at frame t of xt (the chunk transposed: c × D,
// column k = dimension k over the frames), S states at a time from state j0: lanes are frames, so
// each entry of the packed L_j⁻¹ is a broadcast scalar and nothing is spent on the zero upper
// triangle or on horizontal sums. B·S ≥ 8 independent accumulation chains keep both FMA ports
// busy (4 cycles of latency each). `lanes` masks the last block of a chunk (B = 1). Writes
// log_norm[j] − ½‖z‖² into lbt (c × N, column j).
template <int B, int S>
inline void EmissionFrames(const KernelModel& m, const double* xt, int c, int t, int j0,
                           __mmask8 lanes, double* lbt) {
  const int d = m.dim;
  const std::size_t tri = static_cast<std::size_t>(d) * (d + 1) / 2;
  const double* row[S];
  const double* v[S];
  for (int s = 0; s < S; ++s) {
    row[s] = m.packed + (j0 + s) * tri;
    v[s] = m.packed_mu + static_cast<std::ptrdiff_t>(j0 + s) * d;
  }
  __m512d sq[S][B];
  for (int s = 0; s < S; ++s)
    for (int b = 0; b < B; ++b) sq[s][b] = _mm512_setzero_pd();
  for (int r = 0; r < d; ++r) {
    __m512d z[S][B];
    for (int s = 0; s < S; ++s) {
      const __m512d neg_v = _mm512_set1_pd(-v[s][r]);
      for (int b = 0; b < B; ++b) z[s][b] = neg_v;
    }
    for (int k = 0; k <= r; ++k) {
      const double* col = xt + static_cast<std::ptrdiff_t>(k) * c + t;
      __m512d xk[B];
      for (int b = 0; b < B; ++b)
        xk[b] = B == 1 ? _mm512_maskz_loadu_pd(lanes, col) : _mm512_loadu_pd(col + 8 * b);
      for (int s = 0; s < S; ++s) {
        const __m512d l = _mm512_set1_pd(row[s][k]);
        for (int b = 0; b < B; ++b) z[s][b] = _mm512_fmadd_pd(l, xk[b], z[s][b]);
      }
    }
    for (int s = 0; s < S; ++s) {
      row[s] += r + 1;
      for (int b = 0; b < B; ++b) sq[s][b] = _mm512_fmadd_pd(z[s][b], z[s][b], sq[s][b]);
    }
  }
  const __m512d half = _mm512_set1_pd(-0.5);
  for (int s = 0; s < S; ++s) {
    const __m512d ln = _mm512_set1_pd(m.log_norm[j0 + s]);
    double* out = lbt + static_cast<std::ptrdiff_t>(j0 + s) * c + t;
    for (int b = 0; b < B; ++b) {
      const __m512d res = _mm512_fmadd_pd(half, sq[s][b], ln);
      if (B == 1)
        _mm512_mask_storeu_pd(out, lanes, res);
      else
        _mm512_storeu_pd(out + 8 * b, res);
    }
  }
}

template <int B>
inline void EmissionAllStates(const KernelModel& m, const double* xt, int c, int t, __mmask8 lanes,
                              double* lbt) {
  // Pairs of states, and a triple rather than a lone state at the end (a lone state has only B
  // chains: half speed).
  int j = 0;
  while (m.states - j >= 2) {
    if (m.states - j == 3) {
      EmissionFrames<B, 3>(m, xt, c, t, j, lanes, lbt);
      return;
    }
    EmissionFrames<B, 2>(m, xt, c, t, j, lanes, lbt);
    j += 2;
  }
  if (j < m.states) EmissionFrames<B, 1>(m, xt, c, t, j, lanes, lbt);
}
#endif

inline void Emission(const KernelModel& m, const double* x, int c, double* log_b, int ld_log_b,
                     double* work) {
  const int n = m.states, d = m.dim, h = m.split, r = d - h, nd = n * d;
#if defined(__AVX512F__)
  // Frames in the vector lanes (EmissionFrames): exactly D(D+1)/2 multiply–adds per state and
  // frame, no packing. work (N·D·c doubles) holds xᵀ (D·c) and log_bᵀ (N·c) when
  // (N−1)(D−1) ≥ 1; otherwise the GEMM path below.
  if ((n - 1) * (d - 1) >= 1) {
    double* xt = work;
    double* lbt = work + static_cast<std::ptrdiff_t>(d) * c;
    // xᵀ by gathers: 8 frames of one dimension per instruction.
    const __m512i stride = _mm512_mullo_epi64(_mm512_set_epi64(7, 6, 5, 4, 3, 2, 1, 0),
                                              _mm512_set1_epi64(d));
    int f = 0;
    for (; f + 8 <= c; f += 8) {
      const double* base = x + static_cast<std::ptrdiff_t>(f) * d;
      for (int k = 0; k < d; ++k) {
        _mm512_storeu_pd(xt + static_cast<std::ptrdiff_t>(k) * c + f,
                         _mm512_i64gather_pd(stride, base + k, 8));
      }
    }
    for (; f < c; ++f) {
      for (int k = 0; k < d; ++k) xt[static_cast<std::ptrdiff_t>(k) * c + f] = x[f * d + k];
    }
    int t = 0;
    for (; t + 32 <= c; t += 32) EmissionAllStates<4>(m, xt, c, t, 0xFF, lbt);
    for (; t < c; t += 8) {
      const __mmask8 lanes = static_cast<__mmask8>((1u << std::min(8, c - t)) - 1u);
      EmissionAllStates<1>(m, xt, c, t, lanes, lbt);
    }
    for (int tt = 0; tt < c; ++tt) {
      double* out = log_b + static_cast<std::ptrdiff_t>(tt) * ld_log_b;
      for (int j = 0; j < n; ++j) out[j] = lbt[static_cast<std::ptrdiff_t>(j) * c + tt];
    }
    return;
  }
#endif
  const Eigen::Map<const Eigen::MatrixXd> xm(x, d, c);
  const Eigen::Map<const Eigen::MatrixXd> left(m.left, nd, h);
  const Eigen::Map<const Eigen::MatrixXd> right(m.right, static_cast<Eigen::Index>(n) * r, r);
  const Eigen::Map<const Eigen::RowVectorXd> um(m.inv_chol_mu, nd);
  // zᵀ (c × N·D) = xᵀ·(L⁻¹)ᵀ − (L⁻¹μ)ᵀ; the broadcast of −(L⁻¹μ)ᵀ is the products' initial value
  // (Eigen would otherwise clear zᵀ before accumulating).
  Eigen::Map<Eigen::MatrixXd> zt(work, c, nd);
  zt.rowwise() = -um;
  if (h > 0) zt.noalias() += xm.topRows(h).transpose() * left.transpose();
  zt.rightCols(static_cast<Eigen::Index>(n) * r).noalias() +=
      xm.bottomRows(r).transpose() * right.transpose();
  // Squared norms down the columns (in place: column j·H, or N·H + j·(D−H) when H = 0, becomes
  // the sum for state j).
  for (int j = 0; j < n; ++j) {
    const Eigen::Index first =
        h > 0 ? static_cast<Eigen::Index>(j) * h
              : static_cast<Eigen::Index>(n) * h + static_cast<Eigen::Index>(j) * r;
    auto acc = zt.col(first).array();
    acc = acc.square();
    for (int i = 1; i < h; ++i)
      acc += zt.col(static_cast<Eigen::Index>(j) * h + i).array().square();
    for (int i = h > 0 ? 0 : 1; i < r; ++i) {
      acc += zt.col(static_cast<Eigen::Index>(n) * h + static_cast<Eigen::Index>(j) * r + i)
                 .array()
                 .square();
    }
    double* out = log_b + j;
    const double* sq = zt.col(first).data();
    const double ln = m.log_norm[j];
    for (int t = 0; t < c; ++t) out[static_cast<std::ptrdiff_t>(t) * ld_log_b] = ln - 0.5 * sq[t];
  }
}

#if defined(__AVX512F__)
// Σ_t γ_t,j0+s · x_t[r0 : r0+8] · x_t[c0 + k] for s < G states and k < 4 columns, over the c
// frames, added into `second`. Rows past D are masked off; columns past D repeat column D−1 (in
// bounds) and are not stored. The 4·G accumulators stay in registers for the whole pass.
template <int G>
inline void MomentTile(int dim, int nd, const double* x, int c, const double* gamma, int ld_gamma,
                       int j0, int r0, int c0, double* second) {
  const __mmask8 rows = static_cast<__mmask8>((1u << std::min(8, dim - r0)) - 1u);
  int col[4];
  for (int k = 0; k < 4; ++k) col[k] = std::min(c0 + k, dim - 1);
  __m512d acc[G][4];
  for (int g = 0; g < G; ++g)
    for (int k = 0; k < 4; ++k) acc[g][k] = _mm512_setzero_pd();
  for (int t = 0; t < c; ++t) {
    const double* xt = x + static_cast<std::ptrdiff_t>(t) * dim;
    const double* gt = gamma + static_cast<std::ptrdiff_t>(t) * ld_gamma + j0;
    const __m512d xr = _mm512_maskz_loadu_pd(rows, xt + r0);
    __m512d b[4];
    for (int k = 0; k < 4; ++k) b[k] = _mm512_set1_pd(xt[col[k]]);
    for (int g = 0; g < G; ++g) {
      const __m512d p = _mm512_mul_pd(xr, _mm512_set1_pd(gt[g]));
      for (int k = 0; k < 4; ++k) acc[g][k] = _mm512_fmadd_pd(p, b[k], acc[g][k]);
    }
  }
  const int cols = std::min(4, dim - c0);
  for (int g = 0; g < G; ++g) {
    for (int k = 0; k < cols; ++k) {
      double* out = second + static_cast<std::ptrdiff_t>(c0 + k) * nd +
                    static_cast<std::ptrdiff_t>(j0 + g) * dim + r0;
      _mm512_mask_storeu_pd(out, rows, _mm512_add_pd(_mm512_maskz_loadu_pd(rows, out), acc[g][k]));
    }
  }
}
#endif

inline void Moments(int states, int dim, const double* x, int c, const double* gamma, int ld_gamma,
                    double* first, double* second, double* work) {
  const int nd = states * dim;
  const Eigen::Map<const Eigen::MatrixXd> xm(x, dim, c);
  const Eigen::Map<const Eigen::MatrixXd, 0, Eigen::OuterStride<>> g(
      gamma, states, c, Eigen::OuterStride<>(ld_gamma));
  Eigen::Map<Eigen::MatrixXd> f(first, dim, states);
  f.noalias() += xm * g.transpose();
#if defined(__AVX512F__)
  // Register-tiled, lower triangle only (8-row tiles × 4 columns up to the tile's last row, up to
  // 4 states at a time), straight from x and γ: no weighted copy k, no packing, ~30 % fewer
  // multiply–adds than the full product. Measured faster than Eigen's k·xᵀ (docs/hmm.md).
  (void)work;
  for (int r0 = 0; r0 < dim; r0 += 8) {
    const int last = std::min(dim, r0 + 8);  // columns 0 … last−1 reach the diagonal
    for (int c0 = 0; c0 < last; c0 += 4) {
      for (int j0 = 0; j0 < states; j0 += 4) {
        switch (std::min(4, states - j0)) {
          case 4:
            MomentTile<4>(dim, nd, x, c, gamma, ld_gamma, j0, r0, c0, second);
            break;
          case 3:
            MomentTile<3>(dim, nd, x, c, gamma, ld_gamma, j0, r0, c0, second);
            break;
          case 2:
            MomentTile<2>(dim, nd, x, c, gamma, ld_gamma, j0, r0, c0, second);
            break;
          default:
            MomentTile<1>(dim, nd, x, c, gamma, ld_gamma, j0, r0, c0, second);
            break;
        }
      }
    }
  }
#else
  // Column t of k is [γ_0t·x_t; γ_1t·x_t; …]; second (N·D × D) += k·xᵀ. This orientation (N·D rows
  // for the micro-kernel's long side, D = 30 columns) measured ~25 % faster than x·kᵀ, whose 30
  // rows leave a ragged remainder of the 12- or 24-row register block.
  for (int t = 0; t < c; ++t) {
    const Eigen::Map<const Eigen::VectorXd> xt(x + static_cast<std::ptrdiff_t>(t) * dim, dim);
    double* kt = work + static_cast<std::ptrdiff_t>(t) * nd;
    for (int j = 0; j < states; ++j) {
      Eigen::Map<Eigen::VectorXd>(kt + j * dim, dim) = g(j, t) * xt;
    }
  }
  const Eigen::Map<const Eigen::MatrixXd> k(work, nd, c);
  Eigen::Map<Eigen::MatrixXd> s(second, nd, dim);
  s.noalias() += k * xm.transpose();
#endif
}

inline void ShiftExp(int states, int c, const double* log_b, double* out, double* shift) {
  for (int t = 0; t < c; ++t) {
    const double* in = log_b + static_cast<std::ptrdiff_t>(t) * states;
    double* o = out + static_cast<std::ptrdiff_t>(t) * states;
    double m = in[0];
    for (int j = 1; j < states; ++j) m = in[j] > m ? in[j] : m;
    shift[t] = m;
    // A frame impossible in every state (all −inf) gets b̃ = 0 rather than exp(NaN).
    const double sub = m > -std::numeric_limits<double>::infinity() ? m : 0.0;
    for (int j = 0; j < states; ++j) o[j] = in[j] - sub;
  }
  Eigen::Map<Eigen::ArrayXd> all(out, static_cast<Eigen::Index>(states) * c);
  all = all.exp();
}
