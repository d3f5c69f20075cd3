#include "snake/cpg.hpp"

#include <algorithm>
#include <cctype>

#include "snake/validate.hpp"

namespace snake {

using detail::fail;

FeedbackForm parse_feedback_form(const std::string& name) {
  std::string lower(name);
  std::transform(lower.begin(), lower.end(), lower.begin(),
                 [](unsigned char ch) { return static_cast<char>(std::tolower(ch)); });
  if (lower == "none") return FeedbackForm::kNone;
  if (lower == "af") return FeedbackForm::kAF;
  if (lower == "mpf") return FeedbackForm::kMPF;
  fail("unknown feedback form '", name, "'; expected 'none', 'af' or 'mpf'");
}

std::string feedback_form_name(FeedbackForm form) {
  switch (form) {
    case FeedbackForm::kNone: return "none";
    case FeedbackForm::kAF: return "af";
    case FeedbackForm::kMPF: return "mpf";
  }
  return "unknown";
}

void MatsuokaParams::validate() const {
  detail::require_finite(a, "a");
  detail::require_finite(b, "b");
  detail::require_positive(tau_r, "tau_r");
  detail::require_positive(tau_a, "tau_a");
  detail::require_finite(c, "c");
  detail::require_finite(a_psi, "a_psi");
  detail::require_finite(w_desc, "w_desc");
  detail::require_finite(w_asc, "w_asc");
}

Eigen::MatrixXd default_coupling(int n_links, const MatsuokaParams& params) {
  if (n_links < 1) fail("n_links must be >= 1, got ", n_links);
  Eigen::MatrixXd w = Eigen::MatrixXd::Zero(n_links, n_links);
  for (int i = 0; i < n_links; ++i) {
    if (i > 0) w(i, i - 1) = params.w_desc;
    if (i + 1 < n_links) w(i, i + 1) = params.w_asc;
  }
  return w;
}

Eigen::MatrixXd head_leading_coupling(int n_links, const MatsuokaParams& params) {
  return default_coupling(n_links, params).transpose();
}

namespace {

// Constant per-step inputs of one network, folded so the derivative has no
// branch on the feedback form: drive = u + c (+ b p for MPF), adapt = p (AF) or 0.
struct StepInputs {
  const double* drive_e;
  const double* drive_f;
  const double* adapt_e;
  const double* adapt_f;
  double inv_r;  // 1 / (Kf tau_r)
  double inv_a;  // 1 / (Kf tau_a)
};

// d(state)/dt for one network. kN > 0 fixes the link count at compile time
// (unrolled loops for the common 4-link robot); kN == 0 uses the runtime n.
template <int kN>
inline void derivative(int n_rt, const double* s, const double* w, double a, double b,
                       const StepInputs& in, double* ds) {
  const int n = kN > 0 ? kN : n_rt;
  const double* xe = s;
  const double* xf = s + n;
  const double* ye = s + 2 * n;
  const double* yf = s + 3 * n;
  for (int i = 0; i < n; ++i) {
    const double ze = std::max(0.0, xe[i]);
    const double zf = std::max(0.0, xf[i]);
    double ce = 0.0;
    double cf = 0.0;
    const double* wi = w + i * n;
    for (int j = 0; j < n; ++j) {
      ce += wi[j] * ye[j];
      cf += wi[j] * yf[j];
    }
    ds[i] = (-xe[i] - a * zf - b * ye[i] - ce + in.drive_e[i]) * in.inv_r;
    ds[n + i] = (-xf[i] - a * ze - b * yf[i] - cf + in.drive_f[i]) * in.inv_r;
    ds[2 * n + i] = (ze - ye[i] - in.adapt_e[i]) * in.inv_a;
    ds[3 * n + i] = (zf - yf[i] - in.adapt_f[i]) * in.inv_a;
  }
}

// Classical RK4 of one network from s0 into s1; work holds 5 * 4n doubles.
template <int kN>
inline void rk4(int n_rt, const double* s0, double* s1, const double* w, double a, double b,
                const StepInputs& in, double dt, double* work) {
  const int n = kN > 0 ? kN : n_rt;
  const int m = 4 * n;
  double* k1 = work;
  double* k2 = work + m;
  double* k3 = work + 2 * m;
  double* k4 = work + 3 * m;
  double* tmp = work + 4 * m;
  derivative<kN>(n, s0, w, a, b, in, k1);
  for (int k = 0; k < m; ++k) tmp[k] = s0[k] + 0.5 * dt * k1[k];
  derivative<kN>(n, tmp, w, a, b, in, k2);
  for (int k = 0; k < m; ++k) tmp[k] = s0[k] + 0.5 * dt * k2[k];
  derivative<kN>(n, tmp, w, a, b, in, k3);
  for (int k = 0; k < m; ++k) tmp[k] = s0[k] + dt * k3[k];
  derivative<kN>(n, tmp, w, a, b, in, k4);
  const double h6 = dt / 6.0;
  for (int k = 0; k < m; ++k) s1[k] = s0[k] + h6 * (k1[k] + 2.0 * k2[k] + 2.0 * k3[k] + k4[k]);
}

template <int kN>
void advance_all(int batch, int n_rt, const MatsuokaParams& prm, FeedbackForm form,
                 const double* w, const double* state, double* next, double dt, const double* u_e,
                 const double* u_f, const double* p_e, const double* p_f, const double* kf,
                 bool kf_shared, double* work) {
  const int n = kN > 0 ? kN : n_rt;
  double* drive_e = work + 5 * 4 * n;
  double* drive_f = drive_e + n;
  double* adapt_e = drive_f + n;
  double* adapt_f = adapt_e + n;
  const double b_mpf = form == FeedbackForm::kMPF ? prm.b : 0.0;
  const double g_af = form == FeedbackForm::kAF ? 1.0 : 0.0;
  for (int k = 0; k < batch; ++k) {
    const int off = k * n;
    for (int i = 0; i < n; ++i) {
      const double pe = p_e ? p_e[off + i] : 0.0;
      const double pf = p_f ? p_f[off + i] : 0.0;
      drive_e[i] = u_e[off + i] + prm.c + b_mpf * pe;
      drive_f[i] = u_f[off + i] + prm.c + b_mpf * pf;
      adapt_e[i] = g_af * pe;
      adapt_f[i] = g_af * pf;
    }
    const double kfk = kf_shared ? kf[0] : kf[k];
    const StepInputs in{drive_e, drive_f, adapt_e, adapt_f, 1.0 / (kfk * prm.tau_r),
                        1.0 / (kfk * prm.tau_a)};
    rk4<kN>(n, state + 4 * off, next + 4 * off, w, prm.a, prm.b, in, dt, work);
  }
}

}  // namespace

MatsuokaBatch::MatsuokaBatch(int batch, int n_links, const MatsuokaParams& params,
                             FeedbackForm form, const std::optional<Eigen::MatrixXd>& coupling)
    : batch_(batch), n_(n_links), params_(params), form_(form) {
  if (batch < 1) fail("batch must be >= 1, got ", batch);
  if (n_links < 1) fail("n_links must be >= 1, got ", n_links);
  params_.validate();
  if (coupling) {
    detail::require_shape(*coupling, n_links, n_links, "coupling");
    detail::require_all_finite(*coupling, "coupling");
    coupling_ = *coupling;
  } else {
    coupling_ = default_coupling(n_links, params_);
  }
  coupling_rm_ = coupling_;
  state_.resize(static_cast<Eigen::Index>(batch) * kStateRows, n_links);
  next_.resizeLike(state_);
  output_.resize(batch, n_links);
  work_.assign(static_cast<size_t>(24) * n_links, 0.0);  // 5 RK4 buffers (4n) + 4 inputs (n)
  reset();
}

void MatsuokaBatch::reset() {
  state_.setZero();
  for (int k = 0; k < batch_; ++k) state_.row(k * kStateRows).setConstant(0.1);
}

void MatsuokaBatch::set_state(const Eigen::Ref<const RowMatrixXd>& state) {
  detail::require_shape(state, state_.rows(), state_.cols(), "state");
  detail::require_all_finite(state, "state");
  state_ = state;
}

RowMatrixXd MatsuokaBatch::output() const {
  RowMatrixXd z(batch_, n_);
  for (int k = 0; k < batch_; ++k)
    z.row(k) = state_.row(k * kStateRows).cwiseMax(0.0) - state_.row(k * kStateRows + 1).cwiseMax(0.0);
  return z;
}

void MatsuokaBatch::check_inputs(double dt, const Eigen::Ref<const RowMatrixXd>& u_e,
                                 const Eigen::Ref<const RowMatrixXd>& u_f,
                                 const Eigen::Ref<const RowMatrixXd>* p_e,
                                 const Eigen::Ref<const RowMatrixXd>* p_f,
                                 const Eigen::Ref<const Eigen::VectorXd>& kf) const {
  detail::require_positive(dt, "dt");
  detail::require_shape(u_e, batch_, n_, "u_e");
  detail::require_shape(u_f, batch_, n_, "u_f");
  detail::require_bounded(u_e, "u_e");
  detail::require_bounded(u_f, "u_f");
  if (p_e) {
    detail::require_shape(*p_e, batch_, n_, "p_e");
    detail::require_bounded(*p_e, "p_e");
  }
  if (p_f) {
    detail::require_shape(*p_f, batch_, n_, "p_f");
    detail::require_bounded(*p_f, "p_f");
  }
  if (kf.size() != 1 && kf.size() != batch_)
    fail("kf must be a scalar or have shape (", batch_, ",), got ", kf.size(), " values");
  for (Eigen::Index k = 0; k < kf.size(); ++k) detail::require_positive(kf[k], "kf");
  detail::require_bounded(kf, "kf");
}

const RowMatrixXd& MatsuokaBatch::advance(double dt, const double* u_e, const double* u_f,
                                          const double* p_e, const double* p_f,
                                          const Eigen::Ref<const Eigen::VectorXd>& kf) {
  const bool shared = kf.size() == 1;
  const double* w = coupling_rm_.data();
  if (n_ == 4) {
    advance_all<4>(batch_, n_, params_, form_, w, state_.data(), next_.data(), dt, u_e, u_f, p_e,
                   p_f, kf.data(), shared, work_.data());
  } else {
    advance_all<0>(batch_, n_, params_, form_, w, state_.data(), next_.data(), dt, u_e, u_f, p_e,
                   p_f, kf.data(), shared, work_.data());
  }
  if (!next_.allFinite())
    fail("integration produced NaN or inf (dt = ", dt, " too large for these inputs?); state unchanged");
  state_.swap(next_);
  for (int k = 0; k < batch_; ++k)
    output_.row(k) =
        state_.row(k * kStateRows).cwiseMax(0.0) - state_.row(k * kStateRows + 1).cwiseMax(0.0);
  return output_;
}

const RowMatrixXd& MatsuokaBatch::step(double dt, const Eigen::Ref<const RowMatrixXd>& u_e,
                                       const Eigen::Ref<const RowMatrixXd>& u_f,
                                       const Eigen::Ref<const RowMatrixXd>& p_e,
                                       const Eigen::Ref<const RowMatrixXd>& p_f,
                                       const Eigen::Ref<const Eigen::VectorXd>& kf) {
  check_inputs(dt, u_e, u_f, &p_e, &p_f, kf);
  // Eigen::Ref of a row-major matrix with matching shape is contiguous by construction
  // only when its outer stride equals n; copy otherwise (rare: sliced numpy views).
  if (u_e.outerStride() != n_ || u_f.outerStride() != n_ || p_e.outerStride() != n_ ||
      p_f.outerStride() != n_) {
    const RowMatrixXd ue = u_e, uf = u_f, pe = p_e, pf = p_f;
    return advance(dt, ue.data(), uf.data(), pe.data(), pf.data(), kf);
  }
  return advance(dt, u_e.data(), u_f.data(), p_e.data(), p_f.data(), kf);
}

const RowMatrixXd& MatsuokaBatch::step(double dt, const Eigen::Ref<const RowMatrixXd>& u_e,
                                       const Eigen::Ref<const RowMatrixXd>& u_f,
                                       const Eigen::Ref<const Eigen::VectorXd>& kf) {
  check_inputs(dt, u_e, u_f, nullptr, nullptr, kf);
  if (u_e.outerStride() != n_ || u_f.outerStride() != n_) {
    const RowMatrixXd ue = u_e, uf = u_f;
    return advance(dt, ue.data(), uf.data(), nullptr, nullptr, kf);
  }
  return advance(dt, u_e.data(), u_f.data(), nullptr, nullptr, kf);
}

MatsuokaNetwork::MatsuokaNetwork(int n_links, const MatsuokaParams& params, FeedbackForm form,
                                 const std::optional<Eigen::MatrixXd>& coupling)
    : batch_(1, n_links, params, form, coupling) {}

Eigen::VectorXd MatsuokaNetwork::output() const { return batch_.output().row(0).transpose(); }

Eigen::VectorXd MatsuokaNetwork::step(double dt, const Eigen::Ref<const Eigen::VectorXd>& u_e,
                                      const Eigen::Ref<const Eigen::VectorXd>& u_f,
                                      const Eigen::Ref<const Eigen::VectorXd>& p_e,
                                      const Eigen::Ref<const Eigen::VectorXd>& p_f, double kf) {
  using RowMap = Eigen::Map<const RowMatrixXd>;
  const Eigen::Index n = n_links();
  for (const auto* v : {&u_e, &u_f, &p_e, &p_f})
    if (v->size() != n) {
      const char* name = v == &u_e ? "u_e" : v == &u_f ? "u_f" : v == &p_e ? "p_e" : "p_f";
      fail(name, " has ", v->size(), " values, expected n_links = ", n);
    }
  const Eigen::VectorXd kfv = Eigen::VectorXd::Constant(1, kf);
  return batch_
      .step(dt, RowMap(u_e.data(), 1, n), RowMap(u_f.data(), 1, n), RowMap(p_e.data(), 1, n),
            RowMap(p_f.data(), 1, n), kfv)
      .row(0)
      .transpose();
}

RowMatrixXd MatsuokaNetwork::rollout(double dt, int n_steps, const Eigen::Ref<const RowMatrixXd>& u_e,
                                     const Eigen::Ref<const RowMatrixXd>& u_f,
                                     const Eigen::Ref<const RowMatrixXd>& p_e,
                                     const Eigen::Ref<const RowMatrixXd>& p_f,
                                     const Eigen::Ref<const Eigen::VectorXd>& kf) {
  if (n_steps < 1) fail("n_steps must be >= 1, got ", n_steps);
  detail::require_positive(dt, "dt");
  const Eigen::Index n = n_links();
  struct Named {
    const Eigen::Ref<const RowMatrixXd>* m;
    const char* name;
  };
  for (const Named& in : {Named{&u_e, "u_e"}, Named{&u_f, "u_f"}, Named{&p_e, "p_e"},
                          Named{&p_f, "p_f"}}) {
    if (in.m->cols() != n || (in.m->rows() != 1 && in.m->rows() != n_steps))
      fail(in.name, " has shape (", in.m->rows(), ", ", in.m->cols(), "), expected (", n,
           ",) or (n_steps=", n_steps, ", ", n, ")");
    detail::require_bounded(*in.m, in.name);
  }
  if (kf.size() != 1 && kf.size() != n_steps)
    fail("kf must be a scalar or have shape (n_steps=", n_steps, ",), got ", kf.size(), " values");
  for (Eigen::Index k = 0; k < kf.size(); ++k) detail::require_positive(kf[k], "kf");
  detail::require_bounded(kf, "kf");

  const RowMatrixXd saved = batch_.state();
  RowMatrixXd z(n_steps, n);
  Eigen::VectorXd kft(1);
  try {
    for (int t = 0; t < n_steps; ++t) {
      auto row = [t](const Eigen::Ref<const RowMatrixXd>& m) {
        return m.row(m.rows() == 1 ? 0 : t);
      };
      kft[0] = kf.size() == 1 ? kf[0] : kf[t];
      const RowMatrixXd ue = row(u_e), uf = row(u_f), pe = row(p_e), pf = row(p_f);
      z.row(t) = batch_.step(dt, ue, uf, pe, pf, kft);
    }
  } catch (...) {
    batch_.set_state(saved);
    throw;
  }
  return z;
}

}  // namespace snake
