// Bindings of snake/mlx90393.hpp, snake/tactile_conditioning.hpp and
// snake/tactile.hpp: MLX90393 unit conversion, baseline/temperature
// conditioning and the magnetic force model (poly / MLS). Field arguments are
// (3,) for one sample or (m, 3) for a batch, in uT; forces in N.
#include <pybind11/stl.h>

#include "numpy_args.hpp"
#include "snake/mlx90393.hpp"
#include "snake/tactile.hpp"
#include "snake/tactile_conditioning.hpp"

namespace snake::bindings {

namespace {

Eigen::VectorXd vector_arg(const py::object& obj, const char* name) {
  if (obj.is_none()) return Eigen::VectorXd();
  Array a = to_array(obj, name);
  if (a.ndim() != 1) throw py::value_error(std::string(name) + " must be 1-D, got shape " + shape_str(a));
  return ConstVecMap(a.data(), a.shape(0));
}

Eigen::Vector3d vec3_arg(const py::object& obj, const char* name) {
  const Eigen::VectorXd v = vector_arg(obj, name);
  if (v.size() != 3) throw py::value_error(std::string(name) + " must have shape (3,)");
  return v;
}

RowMatrixXd matrix_any(const py::object& obj, const char* name) {
  Array a = to_array(obj, name);
  if (a.ndim() != 2) throw py::value_error(std::string(name) + " must be 2-D, got shape " + shape_str(a));
  return ConstRowMap(a.data(), a.shape(0), a.shape(1));
}

py::dict stats_dict(const TactileFitStats& s) {
  py::dict d;
  d["samples"] = s.samples;
  d["coefficients"] = s.coefficients;
  d["rmse"] = to_numpy(s.rmse);
  d["rmse_magnitude"] = s.rmse_magnitude;
  d["condition"] = s.condition;
  d["grown_nodes"] = s.grown_nodes;
  return d;
}

py::dict state_dict(const TactileForceModel::State& s) {
  py::dict d;
  d["method"] = to_string(s.method);
  d["order"] = s.order;
  d["weight"] = to_string(s.weight);
  d["h"] = s.h;
  d["offset"] = to_numpy(s.offset);
  d["scale"] = to_numpy(s.scale);
  d["br_epsilon"] = s.br_epsilon;
  d["grid"] = py::make_tuple(s.grid_z, s.grid_r);
  d["node_radius"] = to_numpy(s.node_radius);
  d["coef_z"] = to_numpy(s.coef_z);
  d["coef_r"] = to_numpy(s.coef_r);
  return d;
}

template <typename T>
T item(const py::dict& d, const char* key) {
  if (!d.contains(key)) throw py::value_error(std::string("model state is missing '") + key + "'");
  try {
    return d[key].cast<T>();
  } catch (const py::cast_error&) {
    throw py::value_error(std::string("model state field '") + key + "' has the wrong type");
  }
}

TactileForceModel::State state_from_dict(const py::dict& d) {
  TactileForceModel::State s;
  s.method = parse_tactile_method(item<std::string>(d, "method"));
  s.order = item<int>(d, "order");
  s.weight = parse_mls_weight(item<std::string>(d, "weight"));
  s.h = item<double>(d, "h");
  const Eigen::VectorXd offset = vector_arg(d["offset"], "offset");
  const Eigen::VectorXd scale = vector_arg(d["scale"], "scale");
  if (offset.size() != 2 || scale.size() != 2) throw py::value_error("offset and scale must have shape (2,)");
  s.offset = offset;
  s.scale = scale;
  s.br_epsilon = item<double>(d, "br_epsilon");
  const auto grid = item<std::pair<int, int>>(d, "grid");
  s.grid_z = grid.first;
  s.grid_r = grid.second;
  s.node_radius = vector_arg(d["node_radius"], "node_radius");
  s.coef_z = matrix_any(d["coef_z"], "coef_z");
  s.coef_r = matrix_any(d["coef_r"], "coef_r");
  return s;
}

}  // namespace

void bind_tactile(py::module_& m) {
  m.attr("TACTILE_MAX_ORDER") = kTactileMaxOrder;
  m.def("tactile_basis_size", &tactile_basis_size, py::arg("order"),
        "Number of basis terms (n + 1)(n + 2) / 2 of the tactile force polynomial of order n.");
  m.def(
      "tactile_basis",
      [](double z, double r, int order) { return to_numpy(tactile_basis(z, r, order)); },
      py::arg("bz"), py::arg("br"), py::arg("order"),
      "The paper's basis z^i r^(k-i) for k = 0..n, i = 0..k at (Bz, Br). Returns (p,).");

  py::class_<Mlx90393Config>(m, "Mlx90393Config",
                             "MLX90393 measurement settings (GAIN_SEL, RES_XYZ, HALLCONF, OSR, "
                             "DIG_FILT) and the chip's TREF.")
      .def(py::init([](int gain_sel, int res_x, int res_y, int res_z, int hallconf, int osr,
                       int dig_filt, double tref, int osr2, int burst_data_rate) {
             Mlx90393Config c{gain_sel, res_x, res_y, res_z,  hallconf,
                              osr,      dig_filt, tref, osr2, burst_data_rate};
             c.validate();
             return c;
           }),
           // defaults: the robot's configuration (firmware/common/sensor_config.h)
           py::arg("gain_sel") = Mlx90393Config{}.gain_sel,
           py::arg("res_x") = Mlx90393Config{}.res_x, py::arg("res_y") = Mlx90393Config{}.res_y,
           py::arg("res_z") = Mlx90393Config{}.res_z,
           py::arg("hallconf") = Mlx90393Config{}.hallconf, py::arg("osr") = Mlx90393Config{}.osr,
           py::arg("dig_filt") = Mlx90393Config{}.dig_filt,
           py::arg("tref") = Mlx90393Config{}.tref, py::arg("osr2") = Mlx90393Config{}.osr2,
           py::arg("burst_data_rate") = Mlx90393Config{}.burst_data_rate)
      .def_readwrite("gain_sel", &Mlx90393Config::gain_sel)
      .def_readwrite("res_x", &Mlx90393Config::res_x)
      .def_readwrite("res_y", &Mlx90393Config::res_y)
      .def_readwrite("res_z", &Mlx90393Config::res_z)
      .def_readwrite("hallconf", &Mlx90393Config::hallconf)
      .def_readwrite("osr", &Mlx90393Config::osr)
      .def_readwrite("dig_filt", &Mlx90393Config::dig_filt)
      .def_readwrite("tref", &Mlx90393Config::tref)
      .def_readwrite("osr2", &Mlx90393Config::osr2)
      .def_readwrite("burst_data_rate", &Mlx90393Config::burst_data_rate)
      .def("validate", &Mlx90393Config::validate, "Raise ValueError if a field is out of range.")
      .def(
          "sensitivity", [](const Mlx90393Config& c) { return to_numpy(c.sensitivity()); },
          "Sensitivity of the x, y, z channels, (3,) uT/LSB (datasheet sensitivity tables).")
      .def(
          "word_range", [](const Mlx90393Config& c) { return to_numpy(c.word_range()); },
          "Usable range of each channel, (3,) uT: +-2^15 LSB (RES 0/1), +-22000 (RES 2), "
          "+-11000 (RES 3).")
      .def("conversion_time_us", &Mlx90393Config::conversion_time_us,
           "Conversion time of one magnetic axis, us (datasheet T_CONVM).")
      .def(
          "to_microtesla",
          [](const Mlx90393Config& c, const py::object& raw) {
            auto [a, single] = samples_arg(raw, 3, "raw");
            return samples_result(mlx90393_to_microtesla(c, samples_view(a)), single);
          },
          py::arg("raw"),
          "Raw output words (unsigned 16-bit, (3,) or (m, 3), x y z) to uT of the same shape.")
      .def(
          "to_words",
          [](const Mlx90393Config& c, const py::object& field) {
            auto [a, single] = samples_arg(field, 3, "B");
            return samples_result(mlx90393_to_words(c, samples_view(a)), single);
          },
          py::arg("B"),
          "Chip output words for fields in uT ((3,) or (m, 3)): RES 0/1 wrap on overflow, "
          "RES 2/3 clip at the word ends.")
      .def(
          "saturated",
          [](const Mlx90393Config& c, const py::object& raw) {
            auto [a, single] = samples_arg(raw, 3, "raw");
            const auto sat = mlx90393_saturated(c, samples_view(a));
            if (single) return py::object(py::bool_(sat[0]));
            py::array_t<bool> out(sat.size());
            for (Eigen::Index i = 0; i < sat.size(); ++i) out.mutable_at(i) = sat[i];
            return py::object(out);
          },
          py::arg("raw"),
          "Per sample: any axis of the raw words outside the usable range (RES 2/3) or at a "
          "word end (RES 0/1). (3,) -> bool, (m, 3) -> (m,) bool.")
      .def(
          "temperature",
          [](const Mlx90393Config& c, const py::object& word) {
            return to_numpy(mlx90393_temperature(c, vector_arg(word, "word")));
          },
          py::arg("word"), "Temperature words (m,) to degC: 35 + (word - tref) / 45.2.")
      .def("__repr__", [](const Mlx90393Config& c) {
        return "Mlx90393Config(gain_sel=" + std::to_string(c.gain_sel) +
               ", res_x=" + std::to_string(c.res_x) + ", res_y=" + std::to_string(c.res_y) +
               ", res_z=" + std::to_string(c.res_z) + ", hallconf=" + std::to_string(c.hallconf) +
               ", osr=" + std::to_string(c.osr) + ", dig_filt=" + std::to_string(c.dig_filt) +
               ", osr2=" + std::to_string(c.osr2) +
               ", burst_data_rate=" + std::to_string(c.burst_data_rate) + ")";
      });

  py::class_<TactileConditioning>(
      m, "TactileConditioning",
      "Baseline removal and temperature compensation: B_c = (B - b0 - d (T - t0)) / "
      "(1 + alpha (T - t0)).")
      .def(py::init<>())
      .def_property(
          "baseline", [](const TactileConditioning& c) { return to_numpy(c.baseline); },
          [](TactileConditioning& c, const py::object& v) { c.baseline = vec3_arg(v, "baseline"); },
          "b0, (3,) uT")
      .def_property(
          "drift", [](const TactileConditioning& c) { return to_numpy(c.drift); },
          [](TactileConditioning& c, const py::object& v) { c.drift = vec3_arg(v, "drift"); },
          "d, (3,) uT/degC")
      .def_readwrite("t_ref", &TactileConditioning::t_ref, "t0, degC")
      .def_readwrite("alpha", &TactileConditioning::alpha, "alpha, 1/degC")
      .def_readwrite("use_temperature", &TactileConditioning::use_temperature)
      .def_static(
          "from_no_contact",
          [](const py::object& field, const py::object& temperature, double alpha,
             double min_span) {
            Array b = to_array(field, "B");
            if (b.ndim() != 2 || b.shape(1) != 3)
              throw py::value_error("B must have shape (k, 3), got " + shape_str(b));
            return TactileConditioning::from_no_contact(samples_view(b),
                                                        vector_arg(temperature, "temperature"),
                                                        alpha, min_span);
          },
          py::arg("B"), py::arg("temperature") = py::none(), py::arg("alpha") = 0.0,
          py::arg("min_span") = 1.0,
          "Estimate b0 (and d, t0 if temperatures span >= min_span degC) from no-contact "
          "fields B (k, 3) uT, temperature (k,) degC or None.")
      .def(
          "rezero",
          [](TactileConditioning& c, const py::object& field, const py::object& temperature) {
            Array b = to_array(field, "B");
            if (b.ndim() != 2 || b.shape(1) != 3)
              throw py::value_error("B must have shape (k, 3), got " + shape_str(b));
            c.rezero(samples_view(b), vector_arg(temperature, "temperature"));
          },
          py::arg("B"), py::arg("temperature") = py::none(),
          "Re-estimate b0 from fresh no-contact fields (k, 3) uT; keeps d, t0, alpha.")
      .def(
          "apply",
          [](const TactileConditioning& c, const py::object& field, const py::object& temperature) {
            auto [b, single] = samples_arg(field, 3, "B");
            return samples_result(c.apply(samples_view(b), vector_arg(temperature, "temperature")),
                                  single);
          },
          py::arg("B"), py::arg("temperature") = py::none(),
          "Conditioned fields of B ((3,) or (m, 3) uT); temperature (m,) degC when compensated.");

  py::class_<TactileForceModel>(m, "TactileForceModel",
                                "Magnetic force model F(B) of one tactile sensor (poly or MLS).")
      .def_static(
          "fit",
          [](const py::object& field, const py::object& force, const std::string& method,
             int order, double h, const std::string& weight, int grid, double min_support,
             const py::object& weights) {
            Array b = to_array(field, "B");
            Array f = to_array(force, "F");
            if (b.ndim() != 2 || b.shape(1) != 3)
              throw py::value_error("B must have shape (m, 3), got " + shape_str(b));
            if (f.ndim() != 2 || f.shape(1) != 3 || f.shape(0) != b.shape(0))
              throw py::value_error("F must have shape (" + std::to_string(b.shape(0)) +
                                    ", 3), got " + shape_str(f));
            TactileFitOptions o;
            o.method = parse_tactile_method(method);
            o.order = order;
            o.h = h;
            o.weight = parse_mls_weight(weight);
            o.grid = grid;
            o.min_support = min_support;
            o.sample_weights = vector_arg(weights, "weights");
            TactileFitStats stats;
            TactileForceModel model = [&] {
              py::gil_scoped_release release;
              return TactileForceModel::fit(samples_view(b), samples_view(f), o, &stats);
            }();
            return py::make_tuple(std::move(model), stats_dict(stats));
          },
          py::arg("B"), py::arg("F"), py::arg("method") = "mls", py::arg("order") = 3,
          py::arg("h") = 0.25, py::arg("weight") = "wendland", py::arg("grid") = 0,
          py::arg("min_support") = 3.0, py::arg("weights") = py::none(),
          "Fit on conditioned fields B (m, 3) uT and forces F (m, 3) N. Returns (model, stats).")
      .def_static(
          "from_state", [](const py::dict& d) { return TactileForceModel(state_from_dict(d)); },
          py::arg("state"), "Rebuild a model from state().")
      .def("state", [](const TactileForceModel& mdl) { return state_dict(mdl.state()); },
           "Everything needed to rebuild the model, as a dict of numbers and arrays.")
      .def_property_readonly("method", [](const TactileForceModel& mdl) { return to_string(mdl.state().method); })
      .def_property_readonly("order", [](const TactileForceModel& mdl) { return mdl.state().order; })
      .def_property_readonly("h", [](const TactileForceModel& mdl) { return mdl.state().h; })
      .def_property_readonly("coefficients", &TactileForceModel::coefficients)
      .def(
          "predict",
          [](const TactileForceModel& mdl, const py::object& field) {
            auto [b, single] = samples_arg(field, 3, "B");
            return samples_result(mdl.predict(samples_view(b)), single);
          },
          py::arg("B"), "Forces (F_x, F_y, F_z) N of conditioned fields B, (3,) or (m, 3) uT.")
      .def(
          "magnitude",
          [](const TactileForceModel& mdl, const py::object& field) -> py::object {
            auto [b, single] = samples_arg(field, 3, "B");
            const Eigen::VectorXd out = mdl.magnitude(samples_view(b));
            if (single) return py::float_(out[0]);
            return to_numpy(out);
          },
          py::arg("B"), "|F| N of fields B: float for (3,), (m,) for (m, 3).")
      .def(
          "evaluate_zr",
          [](const TactileForceModel& mdl, double bz, double br) {
            const Eigen::Vector2d v = mdl.evaluate_zr(bz, br);
            return py::make_tuple(v[0], v[1]);
          },
          py::arg("bz"), py::arg("br"), "(F_z, F_r) N at one (Bz, Br) uT.")
      .def(
          "paper_coefficients",
          [](const TactileForceModel& mdl) {
            auto [cz, cr] = mdl.paper_coefficients();
            return py::make_tuple(to_numpy(cz), to_numpy(cr));
          },
          "poly only: (C_z, C_r), each (p,), in the paper's raw basis Bz^i Br^(k-i), N/uT^k.");
}

}  // namespace snake::bindings
