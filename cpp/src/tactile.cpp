#include "snake/tactile.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <vector>

#include "snake/validate.hpp"

namespace snake {

using detail::fail;

namespace {

constexpr int kMaxTerms = (kTactileMaxOrder + 1) * (kTactileMaxOrder + 2) / 2;
constexpr double kMaxLocalCondition2 = 1e-8;  // 1 / cond(A) bound of an MLS node
constexpr double kMaxCentroidOffset = 0.5;    // support centroid offset, in radii

// Basis terms z^i r^(k-i) into out[0..p), no allocation.
inline void basis_into(double z, double r, int order, double* out) {
  double zp[kTactileMaxOrder + 1], rp[kTactileMaxOrder + 1];
  zp[0] = rp[0] = 1.0;
  for (int k = 1; k <= order; ++k) zp[k] = zp[k - 1] * z, rp[k] = rp[k - 1] * r;
  int j = 0;
  for (int k = 0; k <= order; ++k)
    for (int i = 0; i <= k; ++i) out[j++] = zp[i] * rp[k - i];
}

inline double dot(const double* a, const double* b, int n) {
  double s = 0.0;
  for (int k = 0; k < n; ++k) s += a[k] * b[k];
  return s;
}

// Shear target: projection of (F_x, F_y) on the field's shear direction.
inline double shear_target(double bx, double by, double fx, double fy, double eps) {
  return (fx * bx + fy * by) / std::max(std::hypot(bx, by), eps);
}

void check_fit_inputs(const Eigen::Ref<const RowMatrixXd>& field,
                      const Eigen::Ref<const RowMatrixXd>& force, const TactileFitOptions& o) {
  if (field.cols() != 3) fail("B must have shape (m, 3), got (", field.rows(), ", ", field.cols(), ")");
  detail::require_shape(force, field.rows(), 3, "F");
  detail::require_all_finite(field, "B");
  detail::require_all_finite(force, "F");
  const int p = tactile_basis_size(o.order);
  if (field.rows() < p)
    fail("fewer samples (", field.rows(), ") than coefficients (", p, ") for order ", o.order);
  if (o.sample_weights.size() != 0) {
    if (o.sample_weights.size() != field.rows())
      fail("weights has ", o.sample_weights.size(), " values for ", field.rows(), " samples");
    detail::require_all_finite(o.sample_weights, "weights");
    if ((o.sample_weights.array() < 0.0).any()) fail("weights must be >= 0");
    if ((o.sample_weights.array() > 0.0).count() < p)
      fail("fewer samples with weight > 0 (", (o.sample_weights.array() > 0.0).count(),
           ") than coefficients (", p, ")");
  }
  if (o.method == TactileMethod::kMls) {
    detail::require_positive(o.h, "h");
    detail::require_positive(o.min_support, "min_support");
    if (o.grid != 0 && (o.grid < 2 || o.grid > 256)) fail("grid must be 0 (auto) or in [2, 256], got ", o.grid);
  }
}

struct Normalized {
  Eigen::VectorXd u, v, fz, fr, w;  // normalized Bz, Br; targets; sample weights
};

Normalized normalize(const Eigen::Ref<const RowMatrixXd>& field,
                     const Eigen::Ref<const RowMatrixXd>& force, const TactileFitOptions& o,
                     TactileForceModel::State& s) {
  const Eigen::Index m = field.rows();
  const Eigen::VectorXd bz = field.col(2);
  const Eigen::VectorXd br = field.leftCols(2).rowwise().norm();
  s.br_epsilon = std::max(1e-6 * br.maxCoeff(), 1e-12);
  if (o.method == TactileMethod::kPoly) {
    // Scale only, so the paper's raw-unit coefficients follow exactly.
    s.offset.setZero();
    s.scale = {bz.cwiseAbs().maxCoeff(), br.maxCoeff()};
  } else {
    s.offset = {bz.minCoeff(), br.minCoeff()};
    s.scale = {bz.maxCoeff() - s.offset[0], br.maxCoeff() - s.offset[1]};
  }
  if (!(s.scale[0] > 0.0)) fail("singular fit: Bz is the same in every sample");
  if (!(s.scale[1] > 0.0)) fail("singular fit: Br is the same in every sample");
  Normalized n;
  n.u = (bz.array() - s.offset[0]) / s.scale[0];
  n.v = (br.array() - s.offset[1]) / s.scale[1];
  n.fz = force.col(2);
  n.fr.resize(m);
  for (Eigen::Index k = 0; k < m; ++k)
    n.fr[k] = shear_target(field(k, 0), field(k, 1), force(k, 0), force(k, 1), s.br_epsilon);
  n.w = o.sample_weights.size() ? o.sample_weights : Eigen::VectorXd::Ones(m);
  return n;
}

double fit_poly(const Normalized& n, int order, TactileForceModel::State& s) {
  const Eigen::Index m = n.u.size();
  const int p = tactile_basis_size(order);
  Eigen::MatrixXd a(m, p);
  Eigen::MatrixXd rhs(m, 2);
  double row[kMaxTerms];
  for (Eigen::Index k = 0; k < m; ++k) {
    const double sw = std::sqrt(n.w[k]);
    basis_into(n.u[k], n.v[k], order, row);
    for (int j = 0; j < p; ++j) a(k, j) = sw * row[j];
    rhs(k, 0) = sw * n.fz[k];
    rhs(k, 1) = sw * n.fr[k];
  }
  Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(a);
  qr.setThreshold(1e-10);
  if (qr.rank() < p)
    fail("singular fit: the order-", order, " design has rank ", qr.rank(), " < ", p,
         " coefficients; the samples do not span (Bz, Br) enough for this order");
  const Eigen::MatrixXd c = qr.solve(rhs);
  s.grid_z = s.grid_r = 1;
  s.node_radius = Eigen::VectorXd::Ones(1);
  s.coef_z = c.col(0).transpose();
  s.coef_r = c.col(1).transpose();
  const auto d = qr.matrixR().diagonal().cwiseAbs();
  return d.maxCoeff() / d.minCoeff();
}

double fit_mls(const Normalized& n, const TactileFitOptions& o, TactileForceModel::State& s,
               int* grown_nodes) {
  const Eigen::Index m = n.u.size();
  const int p = tactile_basis_size(o.order);
  const bool gauss = o.weight == MlsWeight::kGaussian;
  const double cut = gauss ? 3.0 : 1.0;  // support radius in units of h
  const int g = o.grid ? o.grid : std::clamp(static_cast<int>(std::ceil(3.0 / o.h)) + 1, 8, 64);
  s.grid_z = s.grid_r = g;
  s.node_radius.resize(g * g);
  s.coef_z.resize(g * g, p);
  s.coef_r.resize(g * g, p);

  // Spatial index: samples bucketed on a regular grid of cell ~ the base support.
  const int nb = std::clamp(static_cast<int>(std::ceil(1.0 / (cut * o.h))), 1, 256);
  auto bin_of = [nb](double x) { return std::clamp(static_cast<int>(x * nb), 0, nb - 1); };
  std::vector<int> start(static_cast<size_t>(nb * nb + 1), 0), order(static_cast<size_t>(m));
  for (Eigen::Index k = 0; k < m; ++k) ++start[bin_of(n.u[k]) * nb + bin_of(n.v[k]) + 1];
  for (int b = 0; b < nb * nb; ++b) start[b + 1] += start[b];
  {
    std::vector<int> fill(start.begin(), start.end() - 1);
    for (Eigen::Index k = 0; k < m; ++k)
      order[fill[bin_of(n.u[k]) * nb + bin_of(n.v[k])]++] = static_cast<int>(k);
  }

  std::vector<int> idx;
  std::vector<double> wts;
  Eigen::MatrixXd phi;
  Eigen::MatrixXd rhs;
  double worst = 0.0;
  *grown_nodes = 0;
  for (int iz = 0; iz < g; ++iz) {
    for (int ir = 0; ir < g; ++ir) {
      const double qu = static_cast<double>(iz) / (g - 1), qv = static_cast<double>(ir) / (g - 1);
      const int node = iz * g + ir;
      bool done = false;
      for (double radius = o.h; !done; radius *= 2.0) {
        const double support = cut * radius;
        idx.clear();
        wts.clear();
        const int b0u = bin_of(qu - support), b1u = bin_of(qu + support);
        const int b0v = bin_of(qv - support), b1v = bin_of(qv + support);
        double sw = 0.0, sw2 = 0.0, su = 0.0, sv = 0.0;
        for (int bu = b0u; bu <= b1u; ++bu) {
          for (int bv = b0v; bv <= b1v; ++bv) {
            const int b = bu * nb + bv;
            for (int t = start[b]; t < start[b + 1]; ++t) {
              const int k = order[t];
              const double d = std::hypot(n.u[k] - qu, n.v[k] - qv) / radius;
              if (d >= cut) continue;
              const double kern = gauss ? std::exp(-d * d)
                                        : std::pow(1.0 - d, 4) * (4.0 * d + 1.0);
              const double w = kern * n.w[k];
              if (w <= 0.0) continue;
              idx.push_back(k);
              wts.push_back(w);
              sw += w;
              sw2 += w * w;
              su += w * (n.u[k] - qu);
              sv += w * (n.v[k] - qv);
            }
          }
        }
        const bool covers_all = support >= 1.5;  // the unit square's diagonal is 1.414
        const double n_eff = sw2 > 0.0 ? sw * sw / sw2 : 0.0;
        // A node whose data sit on one side of it (weighted centroid more than
        // half a radius away) would extrapolate its local polynomial across the
        // empty side: grow it towards the global fit instead.
        const double lopsided = sw > 0.0 ? std::hypot(su, sv) / (sw * radius) : 1.0;
        if ((n_eff < o.min_support * p || lopsided > kMaxCentroidOffset) && !covers_all) continue;
        const Eigen::Index q = static_cast<Eigen::Index>(idx.size());
        phi.resize(q, p);
        rhs.resize(q, 2);
        double row[kMaxTerms];
        for (Eigen::Index t = 0; t < q; ++t) {
          const int k = idx[t];
          const double sq = std::sqrt(wts[t]);
          basis_into((n.u[k] - qu) / radius, (n.v[k] - qv) / radius, o.order, row);
          for (int j = 0; j < p; ++j) phi(t, j) = sq * row[j];
          rhs(t, 0) = sq * n.fz[k];
          rhs(t, 1) = sq * n.fr[k];
        }
        const Eigen::MatrixXd a = phi.transpose() * phi;
        const Eigen::MatrixXd b = phi.transpose() * rhs;
        Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(a);
        const double lo = eig.eigenvalues().minCoeff(), hi = eig.eigenvalues().maxCoeff();
        // Local coordinates are O(1), so a patch that spans the plane gives a
        // design condition of 10..100; 1e4 (1e8 on the normal matrix) flags
        // data on a thin strip, where the local polynomial would extrapolate
        // wildly across the strip.
        // With all samples in the support only true rank deficiency counts (the
        // node then is a weighted global fit, conditioned like the poly method).
        const double bound = covers_all ? 1e-14 : kMaxLocalCondition2;
        const bool well_posed = q >= p && hi > 0.0 && lo > bound * hi;
        if (!well_posed) {
          if (covers_all)
            fail("singular fit: the MLS system at node (", iz, ", ", ir,
                 ") is rank deficient even with all samples; the samples do not span (Bz, Br) "
                 "enough for order ", o.order);
          continue;
        }
        const Eigen::MatrixXd c =
            eig.eigenvectors() * (eig.eigenvectors().transpose() * b).cwiseQuotient(
                                     eig.eigenvalues().replicate(1, 2));
        s.coef_z.row(node) = c.col(0).transpose();
        s.coef_r.row(node) = c.col(1).transpose();
        s.node_radius[node] = radius;
        if (radius > o.h) ++*grown_nodes;
        worst = std::max(worst, std::sqrt(hi / lo));
        done = true;
      }
    }
  }
  return worst;
}

}  // namespace

int tactile_basis_size(int order) {
  if (order < 0 || order > kTactileMaxOrder)
    fail("order must be in [0, ", kTactileMaxOrder, "], got ", order);
  return (order + 1) * (order + 2) / 2;
}

Eigen::VectorXd tactile_basis(double z, double r, int order) {
  Eigen::VectorXd out(tactile_basis_size(order));
  basis_into(z, r, order, out.data());
  return out;
}

TactileMethod parse_tactile_method(const std::string& name) {
  if (name == "poly") return TactileMethod::kPoly;
  if (name == "mls") return TactileMethod::kMls;
  fail("method must be 'poly' or 'mls', got '", name, "'");
}

MlsWeight parse_mls_weight(const std::string& name) {
  if (name == "wendland") return MlsWeight::kWendland;
  if (name == "gaussian") return MlsWeight::kGaussian;
  fail("weight must be 'wendland' or 'gaussian', got '", name, "'");
}

std::string to_string(TactileMethod method) { return method == TactileMethod::kPoly ? "poly" : "mls"; }
std::string to_string(MlsWeight weight) {
  return weight == MlsWeight::kWendland ? "wendland" : "gaussian";
}

TactileForceModel::TactileForceModel(State state) : state_(std::move(state)) {
  const State& s = state_;
  const int p = tactile_basis_size(s.order);
  if (s.method == TactileMethod::kPoly && (s.grid_z != 1 || s.grid_r != 1))
    fail("poly model must have a 1 x 1 grid, got ", s.grid_z, " x ", s.grid_r);
  if (s.method == TactileMethod::kMls) {
    if (s.grid_z < 2 || s.grid_r < 2) fail("MLS grid must be at least 2 x 2, got ", s.grid_z, " x ", s.grid_r);
    detail::require_positive(s.h, "h");
  }
  const Eigen::Index nodes = static_cast<Eigen::Index>(s.grid_z) * s.grid_r;
  detail::require_shape(s.coef_z, nodes, p, "coef_z");
  detail::require_shape(s.coef_r, nodes, p, "coef_r");
  if (s.node_radius.size() != nodes) fail("node_radius has ", s.node_radius.size(), " values, expected ", nodes);
  detail::require_all_finite(s.coef_z, "coef_z");
  detail::require_all_finite(s.coef_r, "coef_r");
  detail::require_all_finite(s.offset, "offset");
  if (!(s.node_radius.array() > 0.0).all() || !s.node_radius.allFinite()) fail("node_radius must be > 0");
  detail::require_positive(s.scale[0], "scale[0]");
  detail::require_positive(s.scale[1], "scale[1]");
  detail::require_positive(s.br_epsilon, "br_epsilon");
}

TactileForceModel TactileForceModel::fit(const Eigen::Ref<const RowMatrixXd>& field,
                                         const Eigen::Ref<const RowMatrixXd>& force,
                                         const TactileFitOptions& options, TactileFitStats* stats) {
  check_fit_inputs(field, force, options);
  State s;
  s.method = options.method;
  s.order = options.order;
  s.weight = options.weight;
  s.h = options.method == TactileMethod::kMls ? options.h : 0.0;
  const Normalized n = normalize(field, force, options, s);
  int grown = 0;
  const double condition = options.method == TactileMethod::kPoly
                               ? fit_poly(n, options.order, s)
                               : fit_mls(n, options, s, &grown);
  TactileForceModel model(std::move(s));
  if (stats) {
    const RowMatrixXd pred = model.predict(field);
    stats->samples = field.rows();
    stats->coefficients = model.coefficients();
    stats->rmse = ((pred - force).array().square().colwise().mean().sqrt()).transpose();
    const Eigen::ArrayXd dm = pred.rowwise().norm() - force.rowwise().norm();
    stats->rmse_magnitude = std::sqrt(dm.square().mean());
    stats->condition = condition;
    stats->grown_nodes = grown;
  }
  return model;
}

Eigen::Vector2d TactileForceModel::evaluate_zr(double bz, double br) const {
  const State& s = state_;
  const double u = (bz - s.offset[0]) / s.scale[0], v = (br - s.offset[1]) / s.scale[1];
  if (s.method == TactileMethod::kPoly) {
    double row[kMaxTerms];
    const int p = tactile_basis_size(s.order);
    basis_into(u, v, s.order, row);
    return {dot(row, s.coef_z.data(), p), dot(row, s.coef_r.data(), p)};
  }
  // Outside the calibrated box the edge nodes' polynomials would extrapolate
  // with their full order; continue linearly from the box edge instead.
  const double uc = std::clamp(u, 0.0, 1.0), vc = std::clamp(v, 0.0, 1.0);
  Eigen::Vector2d out = blend_nodes(uc, vc);
  constexpr double kStep = 1e-3;  // inward finite-difference step, normalized units
  if (u != uc) {
    const double step = u > uc ? kStep : -kStep;
    out += (out - blend_nodes(uc - step, vc)) * ((u - uc) / step);
  }
  if (v != vc) {
    const double step = v > vc ? kStep : -kStep;
    out += (blend_nodes(uc, vc) - blend_nodes(uc, vc - step)) * ((v - vc) / step);
  }
  return out;
}

Eigen::Vector2d TactileForceModel::blend_nodes(double u, double v) const {
  const State& s = state_;
  const int p = tactile_basis_size(s.order);
  double row[kMaxTerms];
  const int gz = s.grid_z, gr = s.grid_r;
  const double gu = u * (gz - 1), gv = v * (gr - 1);
  const int iz = std::clamp(static_cast<int>(std::floor(gu)), 0, gz - 2);
  const int ir = std::clamp(static_cast<int>(std::floor(gv)), 0, gr - 2);
  const double tu = std::clamp(gu - iz, 0.0, 1.0), tv = std::clamp(gv - ir, 0.0, 1.0);
  Eigen::Vector2d out = Eigen::Vector2d::Zero();
  for (int dz = 0; dz < 2; ++dz) {
    for (int dr = 0; dr < 2; ++dr) {
      const double blend = (dz ? tu : 1.0 - tu) * (dr ? tv : 1.0 - tv);
      if (blend == 0.0) continue;
      const int node = (iz + dz) * gr + (ir + dr);
      const double rad = s.node_radius[node];
      const double nu = static_cast<double>(iz + dz) / (gz - 1);
      const double nv = static_cast<double>(ir + dr) / (gr - 1);
      basis_into((u - nu) / rad, (v - nv) / rad, s.order, row);
      out[0] += blend * dot(row, s.coef_z.row(node).data(), p);
      out[1] += blend * dot(row, s.coef_r.row(node).data(), p);
    }
  }
  return out;
}

Eigen::Vector3d TactileForceModel::predict_one(const Eigen::Vector3d& b) const {
  const double br = std::hypot(b[0], b[1]);
  const Eigen::Vector2d zr = evaluate_zr(b[2], br);
  const double k = zr[1] / std::max(br, state_.br_epsilon);
  return {b[0] * k, b[1] * k, zr[0]};
}

RowMatrixXd TactileForceModel::predict(const Eigen::Ref<const RowMatrixXd>& field) const {
  if (field.cols() != 3) fail("B must have shape (m, 3), got (", field.rows(), ", ", field.cols(), ")");
  detail::require_all_finite(field, "B");
  RowMatrixXd out(field.rows(), 3);
  for (Eigen::Index k = 0; k < field.rows(); ++k)
    out.row(k) = predict_one(field.row(k).transpose()).transpose();
  return out;
}

Eigen::VectorXd TactileForceModel::magnitude(const Eigen::Ref<const RowMatrixXd>& field) const {
  return predict(field).rowwise().norm();
}

std::pair<Eigen::VectorXd, Eigen::VectorXd> TactileForceModel::paper_coefficients() const {
  if (state_.method != TactileMethod::kPoly)
    fail("paper_coefficients: only a 'poly' model has one global coefficient set");
  const int p = coefficients();
  Eigen::VectorXd cz(p), cr(p);
  int j = 0;
  for (int k = 0; k <= state_.order; ++k) {
    for (int i = 0; i <= k; ++i, ++j) {
      const double unit = std::pow(state_.scale[0], i) * std::pow(state_.scale[1], k - i);
      cz[j] = state_.coef_z(0, j) / unit;
      cr[j] = state_.coef_r(0, j) / unit;
    }
  }
  return {cz, cr};
}

}  // namespace snake
