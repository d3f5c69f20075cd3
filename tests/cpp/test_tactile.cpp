#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "snake/mlx90393.hpp"
#include "snake/tactile.hpp"
#include "snake/tactile_conditioning.hpp"

namespace {

using snake::RowMatrixXd;
using snake::TactileFitOptions;
using snake::TactileForceModel;
using snake::TactileMethod;

// Fields on a disc of shear radius up to 800 uT and Bz in [-200, 1500] uT, the
// order of magnitude of the dipole sensor's conditioned fields.
RowMatrixXd random_fields(int m, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> uz(-200.0, 1500.0), ur(0.0, 800.0), ua(-M_PI, M_PI);
  RowMatrixXd b(m, 3);
  for (int k = 0; k < m; ++k) {
    const double r = ur(rng), a = ua(rng);
    b.row(k) << r * std::cos(a), r * std::sin(a), uz(rng);
  }
  return b;
}

// Forces from given (F_z, F_r) functions of (Bz, Br), shear along the field.
template <typename Fz, typename Fr>
RowMatrixXd forces_of(const RowMatrixXd& b, Fz fz, Fr fr) {
  RowMatrixXd f(b.rows(), 3);
  for (Eigen::Index k = 0; k < b.rows(); ++k) {
    const double br = std::hypot(b(k, 0), b(k, 1));
    const double s = fr(b(k, 2), br);
    f.row(k) << b(k, 0) / br * s, b(k, 1) / br * s, fz(b(k, 2), br);
  }
  return f;
}

double rmse(const RowMatrixXd& a, const RowMatrixXd& b) {
  return std::sqrt((a - b).squaredNorm() / static_cast<double>(a.size()));
}

TEST(TactileBasis, SizeAndPaperOrder) {
  EXPECT_EQ(snake::tactile_basis_size(0), 1);
  EXPECT_EQ(snake::tactile_basis_size(3), 10);
  EXPECT_THROW(snake::tactile_basis_size(-1), std::invalid_argument);
  EXPECT_THROW(snake::tactile_basis_size(snake::kTactileMaxOrder + 1), std::invalid_argument);
  // k = 0: 1; k = 1: r, z; k = 2: r^2, z r, z^2.
  const Eigen::VectorXd phi = snake::tactile_basis(2.0, 3.0, 2);
  ASSERT_EQ(phi.size(), 6);
  const double expected[] = {1.0, 3.0, 2.0, 9.0, 6.0, 4.0};
  for (int j = 0; j < 6; ++j) EXPECT_DOUBLE_EQ(phi[j], expected[j]);
}

// MLX90393 datasheet rev. 011 (Melexis 3901090393, 24 Sep 2024), Table 17 "Sensitivity
// table for given gain and resolution selection for HALLCONF=0xC" (uT/LSB, TC off,
// 25 degC), typed as printed: [GAIN_SEL][RES], XY and Z. The same numbers are in the
// public drivers (e.g. pantaluna's esp32 mjd_mlx90393, "Table 14" of an older revision).
const double kTable17Xy[8][4] = {{0.751, 1.502, 3.004, 6.009}, {0.601, 1.202, 2.403, 4.840},
                                 {0.451, 0.901, 1.803, 3.605}, {0.376, 0.751, 1.502, 3.004},
                                 {0.300, 0.601, 1.202, 2.403}, {0.250, 0.501, 1.001, 2.003},
                                 {0.200, 0.401, 0.801, 1.602}, {0.150, 0.300, 0.601, 1.202}};
const double kTable17Z[8][4] = {{1.210, 2.420, 4.840, 9.680}, {0.968, 1.936, 3.872, 7.744},
                                {0.726, 1.452, 2.904, 5.808}, {0.605, 1.210, 2.420, 4.840},
                                {0.484, 0.968, 1.936, 3.872}, {0.403, 0.807, 1.613, 3.227},
                                {0.323, 0.645, 1.291, 2.581}, {0.242, 0.484, 0.968, 1.936}};

// The model is the RES 0 column times 2^RES (one RES step drops one of the ADC's
// 19 bits). Each printed entry is rounded to 0.0005 and the RES 0 entry's rounding
// is multiplied by 2^RES, so the model may differ from the RES column by
// (2^RES + 1) x 0.0005. One entry is outside that: GAIN_SEL 1, RES 3, XY prints
// 4.840 where its own row gives 2 x 2.403 = 4.806 and 8 x 0.601 = 4.808 (a misprint,
// 0.7 %: the Z column's 4.840 at GAIN_SEL 0, RES 2); the model keeps 4.808.
TEST(Mlx90393, SensitivityFollowsDatasheetTable17) {
  snake::Mlx90393Config c;
  c.hallconf = 0xC;
  for (int g = 0; g < 8; ++g) {
    for (int r = 0; r < 4; ++r) {
      c.gain_sel = g;
      c.res_x = c.res_y = c.res_z = r;
      const double tol = (std::ldexp(1.0, r) + 1.0) * 0.0005 + 1e-9;
      const Eigen::Vector3d s = c.sensitivity();
      if (g == 1 && r == 3) {
        EXPECT_NEAR(s[0], 8 * 0.601, 1e-12);
        EXPECT_GT(kTable17Xy[g][r] - s[0], 0.03);  // the misprint
      } else {
        EXPECT_NEAR(s[0], kTable17Xy[g][r], tol) << "gain " << g << " res " << r;
        EXPECT_NEAR(s[1], kTable17Xy[g][r], tol) << "gain " << g << " res " << r;
      }
      EXPECT_NEAR(s[2], kTable17Z[g][r], tol) << "gain " << g << " res " << r;
    }
  }
}

// HALLCONF 0x0 has no table in rev. 011: footnote 11 of Tables 17/18 says the
// sensitivity "scales with a factor 98/75", e.g. 0.150 -> 0.196 uT/LSB (the one
// printed value); tedyapo/arduino-MLX90393 (ESPHome's backend) uses 0.196 / 0.316 at
// GAIN_SEL 7. Several drivers label Table 18 (HALLCONF 0xC at 35 degC: 0.787 ...
// 0.157 XY) as HALLCONF 0x0; it is not, and is not used.
TEST(Mlx90393, Hallconf0IsTable17Times98Over75) {
  snake::Mlx90393Config c;
  c.hallconf = 0x0;
  c.res_x = c.res_y = c.res_z = 0;
  c.gain_sel = 7;
  EXPECT_NEAR(c.sensitivity()[0], 0.196, 0.0005);  // footnote 11
  EXPECT_NEAR(c.sensitivity()[2], 0.316, 0.0005);  // tedyapo/arduino-MLX90393
  for (int g = 0; g < 8; ++g) {
    c.gain_sel = g;
    // the footnote's factor applied to the typed Table 17, to the table's rounding
    EXPECT_NEAR(c.sensitivity()[1], kTable17Xy[g][0] * 98.0 / 75.0, 0.0007) << "gain " << g;
    EXPECT_NEAR(c.sensitivity()[2], kTable17Z[g][0] * 98.0 / 75.0, 0.0007) << "gain " << g;
  }
  c.gain_sel = 0;
  EXPECT_GT(std::abs(c.sensitivity()[0] - 0.787), 0.1);  // not Table 18's 35 degC value
}

TEST(Mlx90393, ConfigurationChecks) {
  snake::Mlx90393Config c;
  c.gain_sel = 8;
  EXPECT_THROW(c.sensitivity(), std::invalid_argument);
  c.gain_sel = 0;
  c.hallconf = 0x5;
  EXPECT_THROW(c.validate(), std::invalid_argument);
  // Table 8: T_CONVM = 67 + 64 * 2^OSR * (2 + 2^DIG_FILT): OSR 1, DIG_FILT 2 -> 67 + 128 * 6.
  snake::Mlx90393Config t;
  t.osr = 1;
  t.dig_filt = 2;
  EXPECT_DOUBLE_EQ(t.conversion_time_us(), 67.0 + 768.0);
}

TEST(Mlx90393, DefaultIsTheRobotConfigurationAndLegal) {
  const snake::Mlx90393Config d;
  EXPECT_NO_THROW(d.validate());
  EXPECT_EQ(d.gain_sel, SNK_MLX_GAIN_SEL);
  EXPECT_EQ(d.res_z, SNK_MLX_RES_XYZ);
  EXPECT_EQ(d.osr, SNK_MLX_OSR);
  EXPECT_EQ(d.dig_filt, SNK_MLX_DIG_FILT);
  // The forbidden (OSR, DIG_FILT) pairs of the datasheet are rejected.
  for (auto [osr, df] : {std::pair{0, 0}, std::pair{0, 1}, std::pair{1, 0}}) {
    snake::Mlx90393Config c;
    c.osr = osr;
    c.dig_filt = df;
    EXPECT_THROW(c.validate(), std::invalid_argument) << osr << "," << df;
  }
}

TEST(Mlx90393, WordFormatsPerResolution) {
  snake::Mlx90393Config c;
  c.res_x = 0;
  c.res_y = 2;
  c.res_z = 3;
  RowMatrixXd raw(2, 3);
  raw << 65535, 32768 + 10, 16384 - 4,  // -1 count, +10 counts, -4 counts
      100, 32768, 16384;               // +100, 0, 0
  const RowMatrixXd b = snake::mlx90393_to_microtesla(c, raw);
  const Eigen::Vector3d s = c.sensitivity();
  EXPECT_DOUBLE_EQ(b(0, 0), -1.0 * s[0]);
  EXPECT_DOUBLE_EQ(b(0, 1), 10.0 * s[1]);
  EXPECT_DOUBLE_EQ(b(0, 2), -4.0 * s[2]);
  EXPECT_DOUBLE_EQ(b(1, 0), 100.0 * s[0]);
  EXPECT_DOUBLE_EQ(b(1, 1), 0.0);
  EXPECT_FALSE(snake::mlx90393_saturated(c, raw).any());
  // Round trip through the chip output is exact on representable fields.
  EXPECT_EQ((snake::mlx90393_to_words(c, b) - raw).cwiseAbs().maxCoeff(), 0.0);
  // Usable ranges, datasheet rev. 011 Table 21 (TCMP_EN = 0): +-2^15 at RES 0/1,
  // +-22000 at RES 2 (0 uT = 2^15 LSB), +-11000 at RES 3 (0 uT = 2^14 LSB).
  const Eigen::Vector3d range = c.word_range();
  EXPECT_DOUBLE_EQ(range[0], 32767 * s[0]);
  EXPECT_DOUBLE_EQ(range[1], 22000 * s[1]);
  EXPECT_DOUBLE_EQ(range[2], 11000 * s[2]);
  // RES 2/3 beyond the usable range: flagged; at the edge: not.
  RowMatrixXd edge(2, 3);
  edge << 0, 32768 + 22000, 16384 - 11000,  //
      0, 32768 + 22001, 16384;
  const auto sat = snake::mlx90393_saturated(c, edge);
  EXPECT_FALSE(sat[0]);
  EXPECT_TRUE(sat[1]);
  // An overflow at RES 0 wraps (two's complement); RES 2/3 words clip at the word ends.
  RowMatrixXd over(1, 3);
  over << (32767 + 5) * s[0], -1e9, 1e9;
  const RowMatrixXd w = snake::mlx90393_to_words(c, over);
  EXPECT_EQ(w(0, 0), 32768.0 + 4.0);  // reads as -32764 counts
  EXPECT_EQ(w(0, 1), 0.0);
  EXPECT_EQ(w(0, 2), 65535.0);
  EXPECT_TRUE(snake::mlx90393_saturated(c, w)[0]);
  RowMatrixXd bad = raw;
  bad(1, 2) = 70000;
  EXPECT_THROW(snake::mlx90393_to_microtesla(c, bad), std::invalid_argument);
  bad(1, 2) = 1.5;
  EXPECT_THROW(snake::mlx90393_to_microtesla(c, bad), std::invalid_argument);
}

TEST(Mlx90393, TemperatureAnchoredAt35C) {
  // 35 + (T - TREF) / 45.2 with TREF from register 0x24: Melexis' application note
  // "MLX90393 temperature compensation" as cited by the RIOT driver (drivers/mlx90393,
  // MLX90393_TEMP_OFFSET 35 degC, resolution 45.2) and pantaluna's mjd_mlx90393; the
  // datasheet (rev. 011 Table 7) gives 45.2 LSB/degC and 46244 LSB at 25 degC.
  snake::Mlx90393Config c;
  c.tref = 46000;  // a chip's own TREF
  Eigen::VectorXd tw(3);
  tw << 46000, 46000 + 452, 46000 - 904;
  const Eigen::VectorXd t = snake::mlx90393_temperature(c, tw);
  EXPECT_DOUBLE_EQ(t[0], 35.0);
  EXPECT_NEAR(t[1], 45.0, 1e-12);
  EXPECT_NEAR(t[2], 15.0, 1e-12);
  // The default TREF (46696 = 46244 + 10 x 45.2, derived, not printed anywhere) keeps
  // Table 7's typical 46244 LSB at 25 degC.
  EXPECT_NEAR(snake::mlx90393_temperature(snake::Mlx90393Config{},
                                          Eigen::VectorXd::Constant(1, 46244))[0],
              25.0, 1e-12);
}

TEST(TactileConditioning, RecoversBaselineAndDrift) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> ut(15.0, 45.0);
  const int k = 200;
  RowMatrixXd b(k, 3);
  Eigen::VectorXd t(k);
  const Eigen::Vector3d b0(12.0, -7.0, 4100.0), d(0.5, -0.2, -4.9);
  for (int r = 0; r < k; ++r) {
    t[r] = ut(rng);
    b.row(r) = (b0 + d * (t[r] - 30.0)).transpose();
  }
  auto c = snake::TactileConditioning::from_no_contact(b, t, -0.0012);
  EXPECT_TRUE(c.use_temperature);
  EXPECT_NEAR((c.drift - d).norm(), 0.0, 1e-9);
  const RowMatrixXd z = c.apply(b, t);
  EXPECT_LT(z.cwiseAbs().maxCoeff(), 1e-8);
  // Re-zeroing after an offset jump keeps the drift.
  RowMatrixXd shifted = b.rowwise() + Eigen::RowVector3d(5.0, 5.0, -30.0);
  c.rezero(shifted, t);
  EXPECT_LT(c.apply(shifted, t).cwiseAbs().maxCoeff(), 1e-8);
  EXPECT_THROW(c.apply(b, Eigen::VectorXd()), std::invalid_argument);
  auto plain = snake::TactileConditioning::from_no_contact(b, Eigen::VectorXd());
  EXPECT_FALSE(plain.use_temperature);
  EXPECT_THROW(plain.apply(b, t), std::invalid_argument);
}

// Both methods reproduce a field -> force map that lies in the basis' span:
// the global fit exactly, and MLS too (moving least squares with a complete
// polynomial basis reproduces polynomials of that degree).
TEST(TactileForceModel, ReproducesPolynomialOfItsOrder) {
  const RowMatrixXd b = random_fields(3000, 1);
  auto fz = [](double z, double r) { return 0.1 + 2e-3 * z - 1e-6 * z * z + 3e-9 * z * z * r; };
  auto fr = [](double z, double r) { return 1e-3 * r + 5e-7 * z * r - 2e-10 * r * r * r; };
  const RowMatrixXd f = forces_of(b, fz, fr);
  for (TactileMethod method : {TactileMethod::kPoly, TactileMethod::kMls}) {
    TactileFitOptions o;
    o.method = method;
    o.order = 3;
    snake::TactileFitStats stats;
    const TactileForceModel model = TactileForceModel::fit(b, f, o, &stats);
    const RowMatrixXd q = random_fields(500, 2);
    // Relative to forces of order 1 N, 1e-7 N is rounding of an exact fit.
    EXPECT_LT(rmse(model.predict(q), forces_of(q, fz, fr)), 1e-7) << snake::to_string(method);
    EXPECT_LT(stats.rmse.maxCoeff(), 1e-7);
    EXPECT_EQ(stats.samples, 3000);
    EXPECT_EQ(stats.coefficients, 10);
  }
  TactileFitOptions o;
  o.method = TactileMethod::kPoly;
  const auto model = TactileForceModel::fit(b, f, o);
  auto [cz, cr] = model.paper_coefficients();
  // Paper order for n = 3: 1, r, z, r^2, zr, z^2, r^3, zr^2, z^2r, z^3.
  EXPECT_NEAR(cz[0], 0.1, 1e-9);
  EXPECT_NEAR(cz[2], 2e-3, 1e-11);
  EXPECT_NEAR(cz[5], -1e-6, 1e-13);
  EXPECT_NEAR(cz[8], 3e-9, 1e-15);
  EXPECT_NEAR(cr[1], 1e-3, 1e-11);
  EXPECT_NEAR(cr[4], 5e-7, 1e-13);
  EXPECT_NEAR(cr[6], -2e-10, 1e-16);
}

// On a map outside the basis (a saturating normal force and a rational shear
// law, like an elastomer approaching the magnet) MLS's local fits beat the
// global polynomial of the same order.
TEST(TactileForceModel, MlsBeatsGlobalFitOnNonPolynomialMap) {
  const RowMatrixXd b = random_fields(6000, 4);
  auto fz = [](double z, double r) { return 1.5 * std::tanh(z / 500.0) + 0.2 * std::exp(-r / 300.0); };
  auto fr = [](double z, double r) { return r / (400.0 + 0.3 * std::abs(z)); };
  const RowMatrixXd f = forces_of(b, fz, fr);
  const RowMatrixXd q = random_fields(1000, 5);
  TactileFitOptions o;
  o.order = 2;
  o.method = TactileMethod::kPoly;
  const double e_poly = rmse(TactileForceModel::fit(b, f, o).predict(q), forces_of(q, fz, fr));
  o.method = TactileMethod::kMls;
  o.h = 0.2;
  const double e_mls = rmse(TactileForceModel::fit(b, f, o).predict(q), forces_of(q, fz, fr));
  EXPECT_LT(e_mls, 0.25 * e_poly) << "poly " << e_poly << " mls " << e_mls;
  o.weight = snake::MlsWeight::kGaussian;
  o.h = 0.08;
  const double e_gauss = rmse(TactileForceModel::fit(b, f, o).predict(q), forces_of(q, fz, fr));
  EXPECT_LT(e_gauss, 0.5 * e_poly) << "poly " << e_poly << " gauss " << e_gauss;
}

TEST(TactileForceModel, ShearDirectionAndZeroShearField) {
  const RowMatrixXd b = random_fields(2000, 6);
  // Shear force points against the shear field (magnet mounted the other way).
  auto fz = [](double z, double) { return 1e-3 * z; };
  auto fr = [](double, double r) { return -1e-3 * r; };
  const RowMatrixXd f = forces_of(b, fz, fr);
  TactileFitOptions o;
  const auto model = TactileForceModel::fit(b, f, o);
  const Eigen::Vector3d p = model.predict_one(Eigen::Vector3d(300.0, 0.0, 100.0));
  EXPECT_NEAR(p[0], -0.3, 1e-6);
  EXPECT_NEAR(p[1], 0.0, 1e-9);
  const Eigen::Vector3d z = model.predict_one(Eigen::Vector3d(0.0, 0.0, 100.0));
  ASSERT_TRUE(z.allFinite());
  EXPECT_EQ(z[0], 0.0);
  EXPECT_EQ(z[1], 0.0);
  EXPECT_NEAR(z[2], 0.1, 1e-6);
}

TEST(TactileForceModel, BadInputThrows) {
  const RowMatrixXd b = random_fields(50, 7);
  const RowMatrixXd f = RowMatrixXd::Ones(50, 3);
  TactileFitOptions o;
  o.order = 8;  // 45 coefficients
  EXPECT_NO_THROW(TactileForceModel::fit(b, f, TactileFitOptions{}));
  o.order = 9;
  EXPECT_THROW(TactileForceModel::fit(b, f, o), std::invalid_argument);
  o.order = 3;
  EXPECT_THROW(TactileForceModel::fit(b.topRows(9), f.topRows(9), o), std::invalid_argument);
  RowMatrixXd nan = b;
  nan(3, 1) = std::nan("");
  EXPECT_THROW(TactileForceModel::fit(nan, f, o), std::invalid_argument);
  EXPECT_THROW(TactileForceModel::fit(b, f.topRows(40), o), std::invalid_argument);
  RowMatrixXd flat = b;
  flat.col(2).setConstant(3.0);  // Bz constant: no z information
  EXPECT_THROW(TactileForceModel::fit(flat, f, o), std::invalid_argument);
  // Only two distinct field samples repeated: rank 2 < 10 coefficients.
  RowMatrixXd two(40, 3);
  for (int k = 0; k < 40; ++k) two.row(k) = b.row(k % 2);
  for (TactileMethod method : {TactileMethod::kPoly, TactileMethod::kMls}) {
    o.method = method;
    EXPECT_THROW(TactileForceModel::fit(two, f.topRows(40), o), std::invalid_argument);
  }
  o.method = TactileMethod::kPoly;
  o.sample_weights = -Eigen::VectorXd::Ones(50);
  EXPECT_THROW(TactileForceModel::fit(b, f, o), std::invalid_argument);
  const auto model = TactileForceModel::fit(b, f, TactileFitOptions{});
  EXPECT_THROW(model.predict(nan), std::invalid_argument);
  auto state = model.state();
  state.coef_z.conservativeResize(state.coef_z.rows() - 1, Eigen::NoChange);
  EXPECT_THROW(TactileForceModel{state}, std::invalid_argument);
}

}  // namespace
