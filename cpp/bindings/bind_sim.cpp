// Bindings of snake/planar_snake.hpp: the per-physics-step mechanics of the
// PyBullet snake (python/snake/sim/simulator.py). The hot path takes PyBullet's
// getJointStates() tuple as is and returns the list setJointMotorControlArray()
// wants, so a physics step costs two PyBullet calls and one call here.
#include <pybind11/stl.h>

#include <limits>
#include <string>
#include <vector>

#include "numpy_args.hpp"
#include "snake/planar_snake.hpp"

namespace snake::bindings {

namespace {

using Mat52 = Eigen::Matrix<double, 5, 2, Eigen::RowMajor>;

py::array_t<double> mat52(const Mat52& m) {
  py::array_t<double> out({py::ssize_t{5}, py::ssize_t{2}});
  std::copy(m.data(), m.data() + 10, out.mutable_data());
  return out;
}

py::array_t<double> vec(const std::vector<double>& v) {
  py::array_t<double> out(static_cast<py::ssize_t>(v.size()));
  std::copy(v.begin(), v.end(), out.mutable_data());
  return out;
}

std::vector<double> vector_arg(const py::handle& obj, py::ssize_t n, const char* name) {
  Array a = to_array(obj, name);
  if (a.ndim() != 1 || (n >= 0 && a.shape(0) != n))
    throw py::value_error(std::string(name) + " must be 1-D" +
                          (n >= 0 ? " of length " + std::to_string(n) : std::string()) +
                          ", got " + shape_str(a));
  return {a.data(), a.data() + a.size()};
}

/// Positions and rates out of getJointStates()'s ((pos, vel, reaction, torque), ...).
class JointStateReader {
 public:
  explicit JointStateReader(int n) : q(n), qd(n) {}
  void read(const py::handle& states) {
    PyObject* seq = states.ptr();
    if (!PyTuple_Check(seq) && !PyList_Check(seq))
      throw py::type_error("joint_states must be the tuple returned by getJointStates");
    const Py_ssize_t n = PySequence_Fast_GET_SIZE(seq);
    if (n != static_cast<Py_ssize_t>(q.size()))
      throw py::value_error("joint_states has " + std::to_string(n) + " joints, expected " +
                            std::to_string(q.size()));
    PyObject** items = PySequence_Fast_ITEMS(seq);
    for (Py_ssize_t k = 0; k < n; ++k) {
      PyObject* s = items[k];
      if (!PyTuple_Check(s) || PyTuple_GET_SIZE(s) < 2)
        throw py::type_error("each joint state must be a tuple (position, velocity, ...)");
      q[k] = PyFloat_AsDouble(PyTuple_GET_ITEM(s, 0));
      qd[k] = PyFloat_AsDouble(PyTuple_GET_ITEM(s, 1));
    }
    if (PyErr_Occurred()) throw py::error_already_set();
  }
  std::vector<double> q, qd;
};

class PySnakeKernel {
 public:
  explicit PySnakeKernel(PlanarSnakeSpec spec)
      : kernel(std::move(spec)), reader(kernel.num_dofs()), tau(kernel.num_dofs()) {}

  void update(const py::handle& states) {
    reader.read(states);
    kernel.update(reader.q.data(), reader.qd.data());
  }

  py::list torques(const py::handle& states, int substep) {
    if (substep < 0 || substep >= schedule.rows())
      throw py::index_error("substep " + std::to_string(substep) + " outside the moment schedule of " +
                            std::to_string(schedule.rows()) + " steps");
    update(states);
    kernel.generalized_forces(schedule.row(substep).data(), tau.data());
    py::list out(tau.size());
    for (size_t k = 0; k < tau.size(); ++k) PyList_SET_ITEM(out.ptr(), k, PyFloat_FromDouble(tau[k]));
    return out;
  }

  PlanarSnakeKernel kernel;
  JointStateReader reader;
  std::vector<double> tau;
  RowMatrixXd schedule;
};

}  // namespace

void bind_sim(py::module_& m) {
  py::class_<PySnakeKernel>(m, "PlanarSnakeKernel",
                            "Per-physics-step mechanics of the planar snake multibody: forward "
                            "kinematics, wheel friction, tactile fields against cylinders and "
                            "their generalized forces (see snake/planar_snake.hpp).")
      .def(py::init([](const py::object& joint_offset, const py::object& com_offset,
                       std::vector<int> body_link, int joints_per_link, double joint_stiffness,
                       double joint_damping, const py::object& normal_force,
                       const py::object& stick, double wheel_mu, double backward_mu,
                       double ground_mu, const py::object& body_force,
                       std::vector<int> field_body, const py::object& field_xy,
                       const py::object& field_side, std::vector<int> field_sensor,
                       double field_radius, double field_stiffness, double obstacle_radius,
                       double bend_limit, double limit_stiffness, double field_mu,
                       double field_slip) {
             PlanarSnakeSpec s;
             s.joint_offset = vector_arg(joint_offset, -1, "joint_offset");
             const auto n = static_cast<py::ssize_t>(s.joint_offset.size());
             s.com_offset = vector_arg(com_offset, n, "com_offset");
             s.body_link = std::move(body_link);
             s.joints_per_link = joints_per_link;
             s.joint_stiffness = joint_stiffness;
             s.joint_damping = joint_damping;
             s.normal_force = vector_arg(normal_force, 5, "normal_force");
             s.stick = vector_arg(stick, 5, "stick");
             s.wheel_mu = wheel_mu;
             s.backward_mu = backward_mu;
             s.ground_mu = ground_mu;
             Array bf = matrix_arg(body_force, 5, 2, "body_force", "(5, 2)");
             std::copy(bf.data(), bf.data() + 10, s.body_force.data());
             const auto nf = static_cast<py::ssize_t>(field_body.size());
             s.field_body = std::move(field_body);
             Array fxy = matrix_arg(field_xy, nf, 2, "field_xy", "(F, 2)");
             for (py::ssize_t k = 0; k < nf; ++k) {
               s.field_x.push_back(fxy.data()[2 * k]);
               s.field_y.push_back(fxy.data()[2 * k + 1]);
             }
             s.field_side = vector_arg(field_side, nf, "field_side");
             s.field_sensor = std::move(field_sensor);
             s.field_radius = field_radius;
             s.field_stiffness = field_stiffness;
             s.obstacle_radius = obstacle_radius;
             s.bend_limit = bend_limit;
             s.limit_stiffness = limit_stiffness;
             s.field_mu = field_mu;
             s.field_slip = field_slip;
             return PySnakeKernel(std::move(s));
           }),
           py::arg("joint_offset"), py::arg("com_offset"), py::arg("body_link"),
           py::arg("joints_per_link"), py::arg("joint_stiffness"), py::arg("joint_damping"),
           py::arg("normal_force"), py::arg("stick"), py::arg("wheel_mu"),
           py::arg("backward_mu"), py::arg("ground_mu"), py::arg("body_force"),
           py::arg("field_body"), py::arg("field_xy"), py::arg("field_side"),
           py::arg("field_sensor"), py::arg("field_radius"), py::arg("field_stiffness"),
           py::arg("obstacle_radius"),
           py::arg("bend_limit") = std::numeric_limits<double>::infinity(),
           py::arg("limit_stiffness") = 0.0, py::arg("field_mu") = 0.0,
           py::arg("field_slip") = 0.05)
      .def_property_readonly("num_dofs", [](const PySnakeKernel& k) { return k.kernel.num_dofs(); })
      .def(
          "set_obstacles",
          [](PySnakeKernel& k, const py::object& centers) {
            Array a = to_array(centers, "centers");
            if (!(a.ndim() == 2 && a.shape(1) == 2) && a.size() != 0)
              throw py::value_error("centers must have shape (M, 2), got " + shape_str(a));
            k.kernel.set_obstacles(a.data(), static_cast<int>(a.size() / 2));
          },
          py::arg("centers"), "Candidate cylinder centres (M, 2) [m] for the tactile fields.")
      .def(
          "set_external",
          [](PySnakeKernel& k, const py::object& forces) {
            if (forces.is_none()) {
              k.kernel.set_external(nullptr);
              return;
            }
            Array a = matrix_arg(forces, 5, 2, "forces", "(5, 2)");
            k.kernel.set_external(a.data());
          },
          py::arg("forces"), "Extra COM forces (5, 2) [N] on B1..B5, or None.")
      .def(
          "set_moment_schedule",
          [](PySnakeKernel& k, const py::object& moments) {
            const int links = (k.kernel.num_dofs() - 3) / k.kernel.spec().joints_per_link;
            Array a = to_array(moments, "moments");
            if (a.ndim() != 2 || a.shape(1) != links)
              throw py::value_error("moments must have shape (S, " + std::to_string(links) +
                                    "), got " + shape_str(a));
            k.schedule = row_view(a, a.shape(0), a.shape(1));
          },
          py::arg("moments"),
          "Link bending moments [N m] of the coming physics steps, shape (S, n_links).")
      .def("update", &PySnakeKernel::update, py::arg("joint_states"),
           "Forward kinematics from getJointStates() of all joints (x, y, head yaw, sub-joints).")
      .def("torques", &PySnakeKernel::torques, py::arg("joint_states"), py::arg("substep"),
           "update(joint_states), then the generalized forces [N, N m] of every joint as a list "
           "(wheels, constant and external forces, tactile fields, and on the sub-joints the "
           "scheduled link moment of `substep` minus stiffness and damping).")
      .def(
          "compute_readings", [](PySnakeKernel& k) { k.kernel.compute_readings(); },
          "Tactile readings of the current state without applying forces.")
      .def_property_readonly("body_pos", [](const PySnakeKernel& k) { return mat52(k.kernel.body_pos()); },
                             "COM positions of B1..B5 [m], (5, 2).")
      .def_property_readonly("body_vel", [](const PySnakeKernel& k) { return mat52(k.kernel.body_vel()); },
                             "COM velocities of B1..B5 [m/s], (5, 2).")
      .def_property_readonly("body_fwd", [](const PySnakeKernel& k) { return mat52(k.kernel.body_fwd()); },
                             "Unit heading axes of B1..B5, (5, 2).")
      .def_property_readonly("q", [](const PySnakeKernel& k) { return vec(k.kernel.q()); },
                             "Joint positions of the last update [m, m, rad...].")
      .def_property_readonly("qd", [](const PySnakeKernel& k) { return vec(k.kernel.qd()); },
                             "Joint rates of the last update [m/s, m/s, rad/s...].")
      .def_property_readonly("readings", [](const PySnakeKernel& k) { return vec(k.kernel.readings()); },
                             "Tactile sensor readings [N], (n_sensors,).");
}

}  // namespace snake::bindings
