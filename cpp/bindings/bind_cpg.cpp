// Bindings of snake/cpg.hpp: MatsuokaParams, MatsuokaNetwork, MatsuokaBatch.
#include <pybind11/eigen.h>
#include <pybind11/stl.h>

#include <sstream>

#include "numpy_args.hpp"
#include "snake/cpg.hpp"

namespace snake::bindings {

namespace {

std::optional<Eigen::MatrixXd> coupling_arg(const py::object& obj, int n_links) {
  if (obj.is_none()) return std::nullopt;
  Array a = to_array(obj, "coupling");
  if (a.ndim() != 2 || a.shape(0) != n_links || a.shape(1) != n_links)
    throw py::value_error("coupling has shape " + shape_str(a) + ", expected (" +
                          std::to_string(n_links) + ", " + std::to_string(n_links) + ")");
  return Eigen::MatrixXd(row_view(a, n_links, n_links));
}

MatsuokaParams params_arg(const py::object& obj) {
  if (obj.is_none()) return MatsuokaParams{};
  try {
    return obj.cast<MatsuokaParams>();
  } catch (const py::cast_error&) {
    throw py::value_error("params must be a snake.MatsuokaParams or None");
  }
}

py::array_t<double> read_only(py::array_t<double> a) {
  py::detail::array_proxy(a.ptr())->flags &= ~py::detail::npy_api::NPY_ARRAY_WRITEABLE_;
  return a;
}

// Rollout inputs: scalar or (n,) held constant, or (n_steps, n) per step.
Array rollout_arg(const py::handle& obj, int n_steps, int n, const char* name) {
  Array a = to_array(obj, name);
  if (a.ndim() == 0 || a.ndim() == 1) {
    return exact_vector_arg(obj, n, name);
  }
  if (a.ndim() != 2 || a.shape(0) != n_steps || a.shape(1) != n)
    throw py::value_error(std::string(name) + " has shape " + shape_str(a) + ", expected (" +
                          std::to_string(n) + ",) or (n_steps=" + std::to_string(n_steps) + ", " +
                          std::to_string(n) + ")");
  return a;
}

std::string params_repr(const MatsuokaParams& p) {
  std::ostringstream out;
  out.precision(17);
  out << "MatsuokaParams(a=" << p.a << ", b=" << p.b << ", tau_r=" << p.tau_r
      << ", tau_a=" << p.tau_a << ", c=" << p.c << ", a_psi=" << p.a_psi
      << ", w_desc=" << p.w_desc << ", w_asc=" << p.w_asc << ")";
  return out.str();
}

}  // namespace

void bind_cpg(py::module_& m) {
  const MatsuokaParams kTable1{};
  py::class_<MatsuokaParams>(m, "MatsuokaParams",
                             "Constant parameters of the Matsuoka CPG network (defaults: the "
                             "paper's Table I). Times in s; weights dimensionless.")
      .def(py::init([](double a, double b, double tau_r, double tau_a, double c, double a_psi,
                       double w_desc, double w_asc) {
             MatsuokaParams p{a, b, tau_r, tau_a, c, a_psi, w_desc, w_asc};
             p.validate();
             return p;
           }),
           // defaults from the struct (Table I is written once, in cpg.hpp)
           py::kw_only(), py::arg("a") = kTable1.a, py::arg("b") = kTable1.b,
           py::arg("tau_r") = kTable1.tau_r, py::arg("tau_a") = kTable1.tau_a,
           py::arg("c") = kTable1.c, py::arg("a_psi") = kTable1.a_psi,
           py::arg("w_desc") = kTable1.w_desc, py::arg("w_asc") = kTable1.w_asc)
      .def_readwrite("a", &MatsuokaParams::a, "mutual inhibition weight a_i")
      .def_readwrite("b", &MatsuokaParams::b, "self-inhibition (adaptation) weight")
      .def_readwrite("tau_r", &MatsuokaParams::tau_r, "discharge time constant [s]")
      .def_readwrite("tau_a", &MatsuokaParams::tau_a, "adaptation time constant [s]")
      .def_readwrite("c", &MatsuokaParams::c, "free-response tonic input")
      .def_readwrite("a_psi", &MatsuokaParams::a_psi, "amplitude ratio: psi_i = a_psi * z_i")
      .def_readwrite("w_desc", &MatsuokaParams::w_desc, "W[i, i-1], from the head-side neighbour")
      .def_readwrite("w_asc", &MatsuokaParams::w_asc, "W[i, i+1], from the tail-side neighbour")
      .def("validate", &MatsuokaParams::validate, "Raise ValueError unless all values are usable.")
      .def("as_dict",
           [](const MatsuokaParams& p) {
             py::dict d;
             d["a"] = p.a, d["b"] = p.b, d["tau_r"] = p.tau_r, d["tau_a"] = p.tau_a;
             d["c"] = p.c, d["a_psi"] = p.a_psi, d["w_desc"] = p.w_desc, d["w_asc"] = p.w_asc;
             return d;
           },
           "The parameters as a plain dict (for configs and logs).")
      .def("__eq__",
           [](const MatsuokaParams& p, const MatsuokaParams& q) {
             return p.a == q.a && p.b == q.b && p.tau_r == q.tau_r && p.tau_a == q.tau_a &&
                    p.c == q.c && p.a_psi == q.a_psi && p.w_desc == q.w_desc && p.w_asc == q.w_asc;
           },
           py::is_operator())
      .def("__repr__", &params_repr)
      .def(py::pickle(
          [](const MatsuokaParams& p) {
            return py::make_tuple(p.a, p.b, p.tau_r, p.tau_a, p.c, p.a_psi, p.w_desc, p.w_asc);
          },
          [](const py::tuple& t) {
            if (t.size() != 8) throw py::value_error("bad MatsuokaParams pickle");
            return MatsuokaParams{t[0].cast<double>(), t[1].cast<double>(), t[2].cast<double>(),
                                  t[3].cast<double>(), t[4].cast<double>(), t[5].cast<double>(),
                                  t[6].cast<double>(), t[7].cast<double>()};
          }));

  m.def("default_coupling",
        [](int n_links, const py::object& params) {
          return default_coupling(n_links, params_arg(params));
        },
        py::arg("n_links") = 4, py::arg("params") = py::none(),
        "Default chain coupling W, shape (n_links, n_links): W[i, i-1] = w_desc, "
        "W[i, i+1] = w_asc, zero elsewhere.");

  m.def("head_leading_coupling",
        [](int n_links, const py::object& params) {
          return head_leading_coupling(n_links, params_arg(params));
        },
        py::arg("n_links") = 4, py::arg("params") = py::none(),
        "Head-leading chain coupling, the transpose of default_coupling: W[i, i-1] = w_asc, "
        "W[i, i+1] = w_desc. Its wave travels from the head to the tail (forward serpentine "
        "locomotion; the envs and the robot host use it).");

  py::class_<MatsuokaNetwork>(m, "MatsuokaNetwork",
                              "One Matsuoka CPG network (one oscillator per link) integrated with "
                              "fixed-step RK4. feedback: 'none' | 'af' | 'mpf'.")
      .def(py::init([](int n_links, const py::object& params, const std::string& feedback,
                       const py::object& coupling) {
             return MatsuokaNetwork(n_links, params_arg(params), parse_feedback_form(feedback),
                                    coupling_arg(coupling, n_links));
           }),
           py::arg("n_links") = 4, py::arg("params") = py::none(), py::arg("feedback") = "af",
           py::arg("coupling") = py::none())
      .def_property_readonly("n_links", &MatsuokaNetwork::n_links)
      .def_property_readonly("feedback",
                             [](const MatsuokaNetwork& n) { return feedback_form_name(n.feedback_form()); })
      .def_property_readonly("params", [](const MatsuokaNetwork& n) { return n.params(); },
                             "A copy of the parameters.")
      .def_property_readonly("coupling", [](const MatsuokaNetwork& n) { return n.coupling(); },
                             "Coupling matrix W, (n_links, n_links).")
      .def_property(
          "state", [](const MatsuokaNetwork& n) { return read_only(to_numpy(n.state())); },
          [](MatsuokaNetwork& n, const py::object& value) {
            Array a = matrix_arg(value, 4, n.n_links(), "state",
                                 ("(4, " + std::to_string(n.n_links()) + ")").c_str());
            if (a.ndim() != 2) throw py::value_error("state must have shape (4, n_links)");
            n.set_state(row_view(a, 4, n.n_links()));
          },
          "State (4, n_links), rows x_e, x_f, y_e, y_f. Read-only copy; assign a whole array to "
          "change it.")
      .def_property_readonly("output",
                             [](const MatsuokaNetwork& n) { return to_numpy(n.output()); },
                             "Link outputs z = max(0, x_e) - max(0, x_f) of the current state, "
                             "(n_links,).")
      .def("reset", &MatsuokaNetwork::reset, "Back to the initial state (x_e = 0.1, rest 0).")
      .def(
          "step",
          [](MatsuokaNetwork& n, double dt, const py::object& u_e, const py::object& u_f,
             const py::object& p_e, const py::object& p_f, double kf) {
            const int k = n.n_links();
            const Array ue = exact_vector_arg(u_e, k, "u_e");
            const Array uf = exact_vector_arg(u_f, k, "u_f");
            // p = None reads zeros; a default-constructed array_t is an empty array
            // (truthy), so presence is tracked explicitly.
            const Eigen::VectorXd zero = Eigen::VectorXd::Zero(k);
            const bool has_pe = !p_e.is_none(), has_pf = !p_f.is_none();
            const Array pe = has_pe ? exact_vector_arg(p_e, k, "p_e") : Array();
            const Array pf = has_pf ? exact_vector_arg(p_f, k, "p_f") : Array();
            return to_numpy(n.step(dt, ConstVecMap(ue.data(), k), ConstVecMap(uf.data(), k),
                                   ConstVecMap(has_pe ? pe.data() : zero.data(), k),
                                   ConstVecMap(has_pf ? pf.data() : zero.data(), k), kf));
          },
          py::arg("dt"), py::arg("u_e"), py::arg("u_f"), py::arg("p_e") = py::none(),
          py::arg("p_f") = py::none(), py::arg("kf") = 1.0,
          "Advance one RK4 step of dt [s]; inputs (n_links,) (a scalar is broadcast), p "
          "defaults to 0. Returns z (n_links,).")
      .def(
          "rollout",
          [](MatsuokaNetwork& n, double dt, int n_steps, const py::object& u_e,
             const py::object& u_f, const py::object& p_e, const py::object& p_f,
             const py::object& kf) {
            if (n_steps < 1) throw py::value_error("n_steps must be >= 1");
            const int k = n.n_links();
            const py::object zero = py::float_(0.0);
            const Array ue = rollout_arg(u_e, n_steps, k, "u_e");
            const Array uf = rollout_arg(u_f, n_steps, k, "u_f");
            const Array pe = rollout_arg(p_e.is_none() ? zero : p_e, n_steps, k, "p_e");
            const Array pf = rollout_arg(p_f.is_none() ? zero : p_f, n_steps, k, "p_f");
            const Array kfa = scalar_or_vector_arg(kf, n_steps, "kf");
            auto view = [](const Array& a) {
              return row_view(a, a.ndim() == 2 ? a.shape(0) : 1, a.shape(a.ndim() - 1));
            };
            return to_numpy(n.rollout(dt, n_steps, view(ue), view(uf), view(pe), view(pf),
                                      ConstVecMap(kfa.data(), kfa.size())));
          },
          py::arg("dt"), py::arg("n_steps"), py::arg("u_e"), py::arg("u_f"),
          py::arg("p_e") = py::none(), py::arg("p_f") = py::none(), py::arg("kf") = 1.0,
          "Run n_steps RK4 steps. Inputs (n_links,) held constant or (n_steps, n_links) per "
          "step; kf scalar or (n_steps,). Returns z after each step, (n_steps, n_links).")
      .def("__repr__", [](const MatsuokaNetwork& n) {
        return "MatsuokaNetwork(n_links=" + std::to_string(n.n_links()) + ", feedback='" +
               feedback_form_name(n.feedback_form()) + "')";
      });

  py::class_<MatsuokaBatch>(m, "MatsuokaBatch",
                            "A batch of independent Matsuoka networks (for vectorized envs), "
                            "sharing parameters and coupling; same math as MatsuokaNetwork.")
      .def(py::init([](int batch, int n_links, const py::object& params,
                       const std::string& feedback, const py::object& coupling) {
             return MatsuokaBatch(batch, n_links, params_arg(params),
                                  parse_feedback_form(feedback), coupling_arg(coupling, n_links));
           }),
           py::arg("batch"), py::arg("n_links") = 4, py::arg("params") = py::none(),
           py::arg("feedback") = "af", py::arg("coupling") = py::none())
      .def_property_readonly("batch", &MatsuokaBatch::batch)
      .def_property_readonly("n_links", &MatsuokaBatch::n_links)
      .def_property_readonly("feedback",
                             [](const MatsuokaBatch& b) { return feedback_form_name(b.feedback_form()); })
      .def_property_readonly("params", [](const MatsuokaBatch& b) { return b.params(); })
      .def_property_readonly("coupling", [](const MatsuokaBatch& b) { return b.coupling(); })
      .def_property(
          "state",
          [](const MatsuokaBatch& b) {
            py::array_t<double> out({static_cast<py::ssize_t>(b.batch()), py::ssize_t{4},
                                     static_cast<py::ssize_t>(b.n_links())});
            std::copy(b.state().data(), b.state().data() + b.state().size(), out.mutable_data());
            return read_only(out);
          },
          [](MatsuokaBatch& b, const py::object& value) {
            Array a = to_array(value, "state");
            if (a.ndim() != 3 || a.shape(0) != b.batch() || a.shape(1) != 4 ||
                a.shape(2) != b.n_links())
              throw py::value_error("state has shape " + shape_str(a) + ", expected (" +
                                    std::to_string(b.batch()) + ", 4, " +
                                    std::to_string(b.n_links()) + ")");
            b.set_state(row_view(a, 4 * b.batch(), b.n_links()));
          },
          "State (batch, 4, n_links), rows x_e, x_f, y_e, y_f per network. Read-only copy; "
          "assign a whole array to change it.")
      .def_property_readonly("output", [](const MatsuokaBatch& b) { return to_numpy(b.output()); },
                             "Link outputs of the current state, (batch, n_links).")
      .def("reset", &MatsuokaBatch::reset, "Every network back to the initial state.")
      .def(
          "step",
          [](MatsuokaBatch& b, double dt, const py::object& u_e, const py::object& u_f,
             const py::object& p_e, const py::object& p_f, const py::object& kf) {
            const int rows = b.batch(), k = b.n_links();
            const std::string shape =
                "(" + std::to_string(rows) + ", " + std::to_string(k) + ")";
            const Array ue = matrix_arg(u_e, rows, k, "u_e", shape.c_str());
            const Array uf = matrix_arg(u_f, rows, k, "u_f", shape.c_str());
            const Array kfa = scalar_or_vector_arg(kf, rows, "kf");
            const ConstVecMap kfv(kfa.data(), kfa.size());
            if (p_e.is_none() && p_f.is_none())
              return to_numpy(b.step(dt, row_view(ue, rows, k), row_view(uf, rows, k), kfv));
            const py::object zero = py::float_(0.0);
            const Array pe = matrix_arg(p_e.is_none() ? zero : p_e, rows, k, "p_e", shape.c_str());
            const Array pf = matrix_arg(p_f.is_none() ? zero : p_f, rows, k, "p_f", shape.c_str());
            return to_numpy(b.step(dt, row_view(ue, rows, k), row_view(uf, rows, k),
                                   row_view(pe, rows, k), row_view(pf, rows, k), kfv));
          },
          py::arg("dt"), py::arg("u_e"), py::arg("u_f"), py::arg("p_e") = py::none(),
          py::arg("p_f") = py::none(), py::arg("kf") = 1.0,
          "Advance every network one RK4 step of dt [s]; inputs (batch, n_links) (a scalar is "
          "broadcast), kf scalar or (batch,). Returns z (batch, n_links).")
      .def("__repr__", [](const MatsuokaBatch& b) {
        return "MatsuokaBatch(batch=" + std::to_string(b.batch()) + ", n_links=" +
               std::to_string(b.n_links()) + ", feedback='" + feedback_form_name(b.feedback_form()) +
               "')";
      });
}

}  // namespace snake::bindings
