// Turning Python arguments into Eigen views for the bindings. float64 C-contiguous
// arrays are viewed in place (no copy on the hot path); other dtypes, lists and
// scalars are converted once. Shape errors raise ValueError naming the argument.
#pragma once

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <Eigen/Core>
#include <algorithm>
#include <sstream>
#include <string>
#include <type_traits>

#include "snake/cpg.hpp"

namespace snake::bindings {

namespace py = pybind11;
using Array = py::array_t<double, py::array::c_style | py::array::forcecast>;
using ConstRowMap = Eigen::Map<const RowMatrixXd>;
using ConstVecMap = Eigen::Map<const Eigen::VectorXd>;

inline std::string shape_str(const py::array& a) {
  std::ostringstream out;
  out << "(";
  for (py::ssize_t d = 0; d < a.ndim(); ++d) out << (d ? ", " : "") << a.shape(d);
  out << (a.ndim() == 1 ? ",)" : ")");
  return out.str();
}

/// Convert any real array-like (bool, int or float) to a float64 C-contiguous array
/// (no copy if it already is one). Complex, object and string data are refused: a
/// cast would silently drop the imaginary part or parse text.
inline Array to_array(const py::handle& obj, const char* name) {
  if (obj.is_none()) throw py::value_error(std::string(name) + " must be an array, got None");
  const py::array raw = py::array::ensure(obj);  // null (Python error cleared) if not an array-like
  const char kind = raw ? raw.dtype().kind() : 'O';
  if (kind != 'b' && kind != 'i' && kind != 'u' && kind != 'f')
    throw py::value_error(std::string(name) + " must be a real number or array of real numbers");
  Array a = Array::ensure(raw);
  if (!a) throw py::value_error(std::string(name) + " must be a real number or array of real numbers");
  return a;
}

/// A scalar becomes a filled (rows, cols) array; otherwise the array must be
/// (rows, cols), or (cols,) when rows == 1.
inline Array matrix_arg(const py::handle& obj, py::ssize_t rows, py::ssize_t cols,
                        const char* name, const char* expected) {
  Array a = to_array(obj, name);
  if (a.ndim() == 0) {
    Array full({rows, cols});
    const double v = *a.data();
    double* out = full.mutable_data();
    for (py::ssize_t k = 0; k < rows * cols; ++k) out[k] = v;
    return full;
  }
  const bool ok = (a.ndim() == 2 && a.shape(0) == rows && a.shape(1) == cols) ||
                  (a.ndim() == 1 && rows == 1 && a.shape(0) == cols);
  if (!ok)
    throw py::value_error(std::string(name) + " has shape " + shape_str(a) + ", expected " +
                          expected);
  return a;
}

/// A scalar becomes a filled (n,) array; otherwise exactly (n,) (no (1, n) rows).
inline Array exact_vector_arg(const py::handle& obj, py::ssize_t n, const char* name) {
  Array a = to_array(obj, name);
  if (a.ndim() == 0) {
    Array full(n);
    std::fill(full.mutable_data(), full.mutable_data() + n, *a.data());
    return full;
  }
  if (a.ndim() != 1 || a.shape(0) != n)
    throw py::value_error(std::string(name) + " has shape " + shape_str(a) + ", expected (" +
                          std::to_string(n) + ",)");
  return a;
}

inline ConstRowMap row_view(const Array& a, Eigen::Index rows, Eigen::Index cols) {
  return ConstRowMap(a.data(), rows, cols);
}

/// Either a scalar (-> length-1 vector) or a 1-D array of length n.
inline Array scalar_or_vector_arg(const py::handle& obj, py::ssize_t n, const char* name) {
  Array a = to_array(obj, name);
  if (a.ndim() == 0) return a.reshape({py::ssize_t{1}});
  if (a.ndim() != 1 || a.shape(0) != n)
    throw py::value_error(std::string(name) + " must be a scalar or have shape (" +
                          std::to_string(n) + ",), got " + shape_str(a));
  return a;
}

/// Samples-by-row argument: (k,) is one sample, (B, k) a batch. Returns the
/// array and whether it was 1-D (so results can be squeezed back).
inline std::pair<Array, bool> samples_arg(const py::handle& obj, py::ssize_t k, const char* name) {
  Array a = to_array(obj, name);
  if ((a.ndim() == 1 && a.shape(0) == k) || (a.ndim() == 2 && a.shape(1) == k))
    return {a, a.ndim() == 1};
  throw py::value_error(std::string(name) + " must have shape (" + std::to_string(k) + ",) or (B, " +
                        std::to_string(k) + "), got " + shape_str(a));
}

inline ConstRowMap samples_view(const Array& a) {
  const Eigen::Index rows = a.ndim() == 1 ? 1 : a.shape(0);
  const Eigen::Index cols = a.ndim() == 1 ? a.shape(0) : a.shape(1);
  return ConstRowMap(a.data(), rows, cols);
}

/// Copy a column vector (fixed or dynamic size) to a new (n,) numpy array.
template <typename Derived,
          typename = std::enable_if_t<Eigen::MatrixBase<Derived>::ColsAtCompileTime == 1>>
py::array_t<double> to_numpy(const Eigen::MatrixBase<Derived>& v) {
  py::array_t<double> out(v.size());
  double* dst = out.mutable_data();
  for (Eigen::Index k = 0; k < v.size(); ++k) dst[k] = v(k);
  return out;
}

/// Copy a row-major matrix to a new (rows, cols) numpy array.
inline py::array_t<double> to_numpy(const RowMatrixXd& m) {
  py::array_t<double> out({m.rows(), m.cols()});
  std::copy(m.data(), m.data() + m.size(), out.mutable_data());
  return out;
}

/// Copy a (B, k) result to numpy, as (k,) when the input was a single sample.
inline py::array_t<double> samples_result(const RowMatrixXd& m, bool single) {
  if (!single) return to_numpy(m);
  py::array_t<double> out(m.cols());
  std::copy(m.data(), m.data() + m.cols(), out.mutable_data());
  return out;
}

}  // namespace snake::bindings
