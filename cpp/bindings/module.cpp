// snake._core: the compiled core. Import it through `snake`, which re-exports
// the public names; this module is private.
#include <pybind11/pybind11.h>

namespace py = pybind11;

namespace snake::bindings {
void bind_cpg(py::module_& m);
void bind_reflex(py::module_& m);
void bind_sim(py::module_& m);
void bind_tactile(py::module_& m);
}  // namespace snake::bindings

PYBIND11_MODULE(_core, m) {
  m.doc() = "snake C++ core: Matsuoka CPG network and contact reflexes";
  m.attr("__version__") = SNAKE_VERSION;
  snake::bindings::bind_cpg(m);
  snake::bindings::bind_reflex(m);
  snake::bindings::bind_sim(m);
  snake::bindings::bind_tactile(m);
}
