// Bindings of snake/reflex.hpp (force normalization, contact vector, local
// reflex, R2's action decoders, their inverse and event trigger) and snake/contact_gate.hpp.
// Each takes one sample (1-D) or a batch (one sample per row) and answers in the same form.
#include <pybind11/stl.h>

#include <string>
#include <tuple>

#include "numpy_args.hpp"
#include "snake/contact_gate.hpp"
#include "snake/reflex.hpp"

namespace snake::bindings {

namespace {

py::tuple pair_result(const FeedbackPair& p, bool single) {
  return py::make_tuple(samples_result(p.p_e, single), samples_result(p.p_f, single));
}

// Both sides (6,) or (B, 6), with the same shape.
std::tuple<Array, Array, bool> sides_arg(const py::object& left, const py::object& right) {
  auto [l, single_l] = samples_arg(left, kSensorsPerSide, "left");
  auto [r, single_r] = samples_arg(right, kSensorsPerSide, "right");
  if (single_l != single_r || (!single_l && l.shape(0) != r.shape(0)))
    throw py::value_error("left " + shape_str(l) + " and right " + shape_str(r) +
                          " must have the same shape");
  return {l, r, single_l};
}

RegulatorTrigger trigger_arg(const std::string& name) {
  if (name == "global") return RegulatorTrigger::kGlobal;
  if (name == "link") return RegulatorTrigger::kPerLink;
  throw py::value_error("trigger must be 'global' or 'link', got '" + name + "'");
}

RegulatorAction mapping_arg(const std::string& name) {
  if (name == "paper") return RegulatorAction::kPaper;
  if (name == "independent") return RegulatorAction::kIndependent;
  throw py::value_error("mapping must be 'paper' or 'independent', got '" + name + "'");
}

}  // namespace

void bind_reflex(py::module_& m) {
  m.attr("NUM_BODIES") = kNumBodies;
  m.attr("NUM_LINKS") = kNumLinks;
  m.attr("SENSORS_PER_SIDE") = kSensorsPerSide;

  m.def(
      "normalize_force",
      [](const py::object& force, double a) -> py::object {
        Array f = to_array(force, "F");
        const Eigen::Map<const Eigen::ArrayXd> flat(f.data(), f.size());
        const Eigen::ArrayXd out = normalize_force(flat, a);
        if (f.ndim() == 0) return py::float_(out[0]);
        std::vector<py::ssize_t> shape(f.shape(), f.shape() + f.ndim());
        py::array_t<double> result(shape);
        std::copy(out.data(), out.data() + out.size(), result.mutable_data());
        return std::move(result);
      },
      py::arg("F"), py::arg("a"),
      "Normalized contact signal sigma(F) = 2 / (1 + exp(-a|F|)) - 1, in [0, 1). F: force "
      "magnitude(s) [N], any shape; a > 0 [1/N]. Returns a float for a scalar F, else an array "
      "of F's shape.");

  m.def(
      "contact_vector",
      [](const py::object& left, const py::object& right) {
        auto [l, r, single] = sides_arg(left, right);
        return samples_result(contact_vector(samples_view(l), samples_view(r)), single);
      },
      py::arg("left"), py::arg("right"),
      "Contact vector N from normalized sensors. left, right: (6,) or (B, 6), ordered "
      "[B1 sensor 1, B1 sensor 2, B2, B3, B4, B5]. Returns (5,) or (B, 5): "
      "N1 = l1 + l2 - r1 - r2, Nk = lk - rk.");

  m.def(
      "local_reflex",
      [](const py::object& contact, double delta) {
        auto [n, single] = samples_arg(contact, kNumBodies, "N");
        return pair_result(local_reflex(samples_view(n), delta), single);
      },
      py::arg("N"), py::arg("delta") = 1e-6,
      "Local reflex map (paper eq. localreflexiverule, D1={1}, D2={2,3}, D3={3,4,5}, D4={5}, "
      "J=[-1,-1,1,1,-1]). N: (5,) or (B, 5). Returns (p_e, p_f), each (4,) or (B, 4), in [0, 1].");

  m.def(
      "regulator_action_size",
      [](const std::string& mapping) { return regulator_action_size(mapping_arg(mapping)); },
      py::arg("mapping"),
      "Number of R2 action values per sample of a mapping: 4 ('paper'), 8 ('independent').");

  m.def(
      "decode_regulator_action",
      [](const py::object& action, const std::string& mapping) {
        const RegulatorAction m = mapping_arg(mapping);
        auto [a, single] = samples_arg(action, regulator_action_size(m), "a");
        return pair_result(decode_regulator_action(samples_view(a), m), single);
      },
      py::arg("a"), py::arg("mapping") = "paper",
      "R2's action decoder. mapping 'paper': a (4,) or (B, 4), p_e = sigmoid(a), p_f = 1 - p_e; "
      "'independent': a (8,) or (B, 8) = [a_e (4), a_f (4)], p_e = clip(a_e, 0, 1), "
      "p_f = clip(a_f, 0, 1) (no feedback, the reflex and graded bends all in range). "
      "Returns (p_e, p_f), each (4,) or (B, 4).");

  m.def(
      "encode_regulator_action",
      [](const py::object& p_e, const py::object& p_f, const std::string& mapping,
         double q_min) {
        auto [e, single_e] = samples_arg(p_e, kNumLinks, "p_e");
        auto [f, single_f] = samples_arg(p_f, kNumLinks, "p_f");
        if (single_e != single_f || (!single_e && e.shape(0) != f.shape(0)))
          throw py::value_error("p_e " + shape_str(e) + " and p_f " + shape_str(f) +
                                " must have the same shape");
        return samples_result(
            encode_regulator_action(samples_view(e), samples_view(f), mapping_arg(mapping),
                                    q_min),
            single_e);
      },
      py::arg("p_e"), py::arg("p_f"), py::arg("mapping"), py::arg("q_min") = 0.02,
      "The R2 action (before the action scale) that decode_regulator_action maps to (p_e, p_f): "
      "'independent' exactly, [p_e, p_f] (8,) or (B, 8); 'paper' (p_e + p_f = 1) the share "
      "q = p_e / (p_e + p_f) clipped to [q_min, 1 - q_min] as logit(q), 0 where p_e + p_f = 0, "
      "(4,) or (B, 4). p_e, p_f: (4,) or (B, 4) in [0, 1].");

  m.def(
      "contact_triggered",
      [](const py::object& force, double eps) -> py::object {
        Array f = to_array(force, "f");
        if (f.ndim() == 0 || f.ndim() > 2)
          throw py::value_error("f must have shape (k,) or (B, k), got " + shape_str(f));
        const std::vector<bool> hit = contact_triggered(samples_view(f), eps);
        if (f.ndim() == 1) return py::bool_(hit[0]);
        py::array_t<bool> out(static_cast<py::ssize_t>(hit.size()));
        for (size_t k = 0; k < hit.size(); ++k) out.mutable_data()[k] = hit[k];
        return std::move(out);
      },
      py::arg("f"), py::arg("eps"),
      "Contact event trigger ||f||_2 > eps. f: (k,) -> bool, or (B, k) -> (B,) bool array; "
      "eps >= 0.");

  m.def(
      "link_contact_triggered",
      [](const py::object& left, const py::object& right, double eps) -> py::object {
        auto [l, r, single] = sides_arg(left, right);
        const RowMatrixXd fired = link_contact_triggered(samples_view(l), samples_view(r), eps);
        py::array_t<bool> out(single ? std::vector<py::ssize_t>{kNumLinks}
                                     : std::vector<py::ssize_t>{fired.rows(), kNumLinks});
        for (Eigen::Index k = 0; k < fired.size(); ++k)
          out.mutable_data()[k] = fired.data()[k] > 0.5;
        return std::move(out);
      },
      py::arg("left"), py::arg("right"), py::arg("eps"),
      "Per-link event trigger: link i fires when the norm of the normalized readings of the "
      "bodies in its reflex set D_i exceeds eps. left, right: (6,) or (B, 6). Returns (4,) or "
      "(B, 4) bool.");

  m.def(
      "regulator_gate",
      [](const py::object& left, const py::object& right, double eps,
         const std::string& trigger) -> py::object {
        auto [l, r, single] = sides_arg(left, right);
        const RowMatrixXd fired =
            regulator_gate(samples_view(l), samples_view(r), eps, trigger_arg(trigger));
        py::array_t<bool> out(single ? std::vector<py::ssize_t>{kNumLinks}
                                     : std::vector<py::ssize_t>{fired.rows(), kNumLinks});
        for (Eigen::Index k = 0; k < fired.size(); ++k)
          out.mutable_data()[k] = fired.data()[k] > 0.5;
        return std::move(out);
      },
      py::arg("left"), py::arg("right"), py::arg("eps"), py::arg("trigger") = "global",
      "Links where R2's feedback reaches the CPG: trigger 'global' all links while "
      "||[left, right]|| > eps, 'link' as link_contact_triggered. left, right: (6,) or (B, 6). "
      "Returns (4,) or (B, 4) bool.");

  m.def(
      "regulator_feedback",
      [](const py::object& action, const py::object& left, const py::object& right, double eps,
         const std::string& trigger, const std::string& mapping) {
        const RegulatorAction m = mapping_arg(mapping);
        auto [a, single_a] = samples_arg(action, regulator_action_size(m), "a");
        auto [l, r, single] = sides_arg(left, right);
        if (single_a != single)
          throw py::value_error("a " + shape_str(a) + " and the readings " + shape_str(l) +
                                " must both be single samples or both batches");
        return pair_result(regulator_feedback(samples_view(a), samples_view(l), samples_view(r),
                                              eps, trigger_arg(trigger), m),
                           single);
      },
      py::arg("a"), py::arg("left"), py::arg("right"), py::arg("eps"),
      py::arg("trigger") = "global", py::arg("mapping") = "paper",
      "R2's sensory feedback: decode_regulator_action(a, mapping) where the event trigger "
      "fires (regulator_gate), 0 elsewhere. trigger 'global' (the paper): all links while "
      "||[left, right]|| > eps; 'link': link i while link_contact_triggered fires for it. "
      "a: (4,) / (B, 4) ('paper') or (8,) / (B, 8) ('independent'), already scaled; left, "
      "right: (6,) or (B, 6). Returns (p_e, p_f), each (4,) or (B, 4).");

  py::class_<ContactGate>(
      m, "ContactGate",
      "Force threshold with hysteresis per tactile sensor, before sigma(F): a sensor touches "
      "from on_force until its force falls below off_force; otherwise it reads 0 N.")
      .def(py::init<int, double, double>(), py::arg("sensors"), py::arg("on_force"),
           py::arg("off_force"),
           "sensors >= 1; 0 <= off_force <= on_force [N].")
      .def(
          "apply",
          [](ContactGate& g, const py::object& force) {
            const Array f = exact_vector_arg(force, g.sensors(), "force");
            const Eigen::Map<const Eigen::ArrayXd> flat(f.data(), f.size());
            return to_numpy(Eigen::VectorXd(g.apply(flat).matrix()));
          },
          py::arg("force"),
          "Gated force magnitudes (sensors,) [N] of force (sensors,) [N]; updates the state.")
      .def("reset", &ContactGate::reset, "Release every sensor.")
      .def_property_readonly("sensors", &ContactGate::sensors)
      .def_property_readonly("on_force", &ContactGate::on_force, "[N]")
      .def_property_readonly("off_force", &ContactGate::off_force, "[N]")
      .def_property_readonly(
          "touching",
          [](const ContactGate& g) {
            py::array_t<bool> out(g.sensors());
            for (int k = 0; k < g.sensors(); ++k) out.mutable_data()[k] = g.touching()[k];
            return out;
          },
          "Touching state (sensors,) bool after the last apply.");
}

}  // namespace snake::bindings
