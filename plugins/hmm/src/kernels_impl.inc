// Included inside a namespace by kernels_baseline.cc, kernels_avx2.cc and kernels_avx512.cc (see
// kernels.h).

inline void Emission(const KernelModel& m, const double* x, int c, double* log_b, int ld_log_b,
                     double* work) {
  const int d = m.dim, nd = m.states * m.dim;
  const Eigen::Map<const Eigen::MatrixXd> xm(x, d, c);
  const Eigen::Map<const Eigen::MatrixXd> u(m.stacked_inv_chol, nd, d);
  const Eigen::Map<const Eigen::VectorXd> um(m.stacked_inv_chol_mu, nd);
  Eigen::Map<Eigen::MatrixXd> z(work, nd, c);
  // z = U·x − Uμ: the broadcast of −Uμ is the product's initial value (Eigen would otherwise clear
  // z before accumulating, and a second pass would subtract).
  z.colwise() = -um;
  z.noalias() += u * xm;
  for (int t = 0; t < c; ++t) {
    double* out = log_b + static_cast<std::ptrdiff_t>(t) * ld_log_b;
    const double* zt = work + static_cast<std::ptrdiff_t>(t) * nd;
    for (int j = 0; j < m.states; ++j) {
      out[j] = m.log_norm[j] - 0.5 * Eigen::Map<const Eigen::VectorXd>(zt + j * d, d).squaredNorm();
    }
  }
}

inline void Moments(int states, int dim, const double* x, int c, const double* gamma, int ld_gamma,
                    double* first, double* second, double* work) {
  const int nd = states * dim;
  const Eigen::Map<const Eigen::MatrixXd> xm(x, dim, c);
  const Eigen::Map<const Eigen::MatrixXd, 0, Eigen::OuterStride<>> g(gamma, states, c,
                                                                     Eigen::OuterStride<>(ld_gamma));
  Eigen::Map<Eigen::MatrixXd> f(first, dim, states);
  f.noalias() += xm * g.transpose();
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
