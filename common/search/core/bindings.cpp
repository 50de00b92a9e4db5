// pybind11 bindings of the search core: numpy arrays in, numpy views out, the GIL released around work.
// The arguments of the per-simulation calls are checked here, where it costs nothing, with the same
// messages as zenzero.search.trees gives for the Python reference; SearchTrees checks the rest.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <cmath>
#include <limits>
#include <string>
#include <type_traits>
#include <vector>

#include "batch.h"

namespace py = pybind11;
using zenzero::Batch;
using zenzero::Params;
using zenzero::Rule;

template <typename T>
using Array = py::array_t<T, py::array::c_style>;

namespace {

std::string shape_text(const std::vector<py::ssize_t>& shape) {
  std::string out = "(";
  for (size_t i = 0; i < shape.size(); ++i) out += (i ? ", " : "") + std::to_string(shape[i]);
  return out + (shape.size() == 1 ? ",)" : ")");
}

// An argument checked for type, dtype, shape and (for floats) finiteness, with the errors of
// zenzero.search.trees (the same messages for the core and the Python reference).
template <typename T>
struct Input {
  py::array array;
  const T* data = nullptr;

  Input(py::handle obj, const char* name, std::vector<py::ssize_t> shape, bool allow_neg_inf = false) {
    if (obj.is_none()) return;
    if (!py::isinstance<py::array>(obj))
      throw py::value_error(std::string(name) + ": expected a numpy array of " + dtype_name() + ", got " +
                            std::string(py::str(obj.get_type().attr("__name__"))));
    array = py::reinterpret_borrow<py::array>(obj);
    if (!array.dtype().is(py::dtype::of<T>()))
      throw py::value_error(std::string(name) + ": expected dtype " + dtype_name() + ", got " +
                            std::string(py::str(array.dtype())));
    std::vector<py::ssize_t> got(array.shape(), array.shape() + array.ndim());
    if (got != shape)
      throw py::value_error(std::string(name) + ": expected shape " + shape_text(shape) + ", got " + shape_text(got));
    if (!(array.flags() & py::array::c_style)) array = Array<T>::ensure(array);
    data = static_cast<const T*>(array.data());
    if constexpr (std::is_same_v<T, float>) {
      for (py::ssize_t i = 0, n = array.size(); i < n; ++i) {
        float x = data[i];
        if (std::isnan(x) || x == std::numeric_limits<float>::infinity() || (!allow_neg_inf && std::isinf(x)))
          throw py::value_error(std::string(name) + (allow_neg_inf ? ": contains NaN or +inf values"
                                                                   : ": contains NaN or infinite values"));
      }
    }
  }

  static std::string dtype_name() { return std::string(py::str(py::dtype::of<T>())); }
};

const uint8_t* bytes(const Input<bool>& in) { return reinterpret_cast<const uint8_t*>(in.data); }

template <typename T>
py::array view(std::vector<T>& v, py::handle owner) {
  return py::array_t<T>({py::ssize_t(v.size())}, {py::ssize_t(sizeof(T))}, v.data(), owner);
}

}  // namespace

PYBIND11_MODULE(_core, m) {
  m.doc() = "zenzero's batched search trees (see zenzero.search.trees.SearchTrees for the Python interface)";

  py::class_<Batch>(m, "Batch")
      .def(py::init([](int batch, int width, int num_simulations, double discount, double pb_c_init, double pb_c_base,
                       bool gumbel, int max_considered, double maxvisit_init, double value_scale, bool value_prefix,
                       bool stochastic, double q_range_floor) {
             Params p;
             p.num_simulations = num_simulations;
             p.discount = discount;
             p.pb_c_init = pb_c_init;
             p.pb_c_base = pb_c_base;
             p.rule = gumbel ? Rule::kGumbel : Rule::kPuct;
             p.max_considered = max_considered;
             p.maxvisit_init = maxvisit_init;
             p.value_scale = value_scale;
             p.value_prefix = value_prefix;
             p.q_range_floor = q_range_floor;
             return new Batch(batch, width, p, stochastic);
           }),
           py::arg("batch"), py::arg("width"), py::arg("num_simulations"), py::arg("discount"), py::arg("pb_c_init"),
           py::arg("pb_c_base"), py::arg("gumbel"), py::arg("max_considered"), py::arg("maxvisit_init"),
           py::arg("value_scale"), py::arg("value_prefix"), py::arg("stochastic"),
           py::arg("q_range_floor") = 0.0)
      .def(
          "reset",
          [](Batch& self, py::handle logits, py::handle values, py::handle legal, py::handle to_play,
             py::handle gumbel) {
            py::ssize_t b = self.batch(), w = self.width();
            Input<float> l(logits, "logits", {b, w}, true), v(values, "values", {b});
            Input<bool> m(legal, "legal", {b, w});
            Input<int8_t> p(to_play, "to_play", {b});
            Input<float> g(gumbel, "gumbel", {b, w});
            if (!l.data || !v.data || !m.data || !p.data) throw py::value_error("logits, values, legal and to_play are required");
            py::gil_scoped_release release;
            self.reset(l.data, v.data, bytes(m), p.data, g.data);
          },
          py::arg("logits"), py::arg("values"), py::arg("legal"), py::arg("to_play"), py::arg("gumbel") = py::none())
      .def("traverse",
           [](Batch& self) {
             py::gil_scoped_release release;
             self.traverse();
           })
      .def(
          "expand",
          [](Batch& self, py::handle logits, py::handle values, py::handle rewards, py::handle legal,
             py::handle terminal, py::handle reset) {
            py::ssize_t b = self.batch(), w = self.width();
            Input<float> l(logits, "logits", {b, w}, true), v(values, "values", {b}), r(rewards, "rewards", {b});
            Input<bool> m(legal, "legal", {b, w}), t(terminal, "terminal", {b}), s(reset, "reset", {b});
            if (!l.data || !v.data || !r.data) throw py::value_error("logits, values and rewards are required");
            py::gil_scoped_release release;
            self.expand(l.data, v.data, r.data, bytes(m), bytes(t), bytes(s));
          },
          py::arg("logits"), py::arg("values"), py::arg("rewards"), py::arg("legal") = py::none(),
          py::arg("terminal") = py::none(), py::arg("reset") = py::none())
      .def("path_slots",
           [](const Batch& self, int max_depth) {
             Array<int64_t> out({py::ssize_t(self.batch()), py::ssize_t(max_depth)});
             int64_t* data = out.mutable_data();
             {
               py::gil_scoped_release release;
               self.path_slots(data, max_depth);
             }
             return out;
           })
      .def("results",
           [](const Batch& self) {
             py::ssize_t b = self.batch(), w = self.width();
             Array<int64_t> visits({b, w});
             Array<double> root_values({b});
             Array<double> q({b, w});
             Array<double> policy({b, w});
             Array<int64_t> action({b});
             int64_t* vd = visits.mutable_data();
             double* rd = root_values.mutable_data();
             double* qd = q.mutable_data();
             double* pd = policy.mutable_data();
             int64_t* ad = action.mutable_data();
             {
               py::gil_scoped_release release;
               self.results(vd, rd, qd, pd, ad);
             }
             return py::make_tuple(visits, root_values, q, policy, action);
           })
      // views of the last traversal, valid for the life of the Batch (each traverse() overwrites them)
      .def_property_readonly("leaf_parent", [](py::object self) { return view(self.cast<Batch&>().leaf_parent_, self); })
      .def_property_readonly("leaf_slot", [](py::object self) { return view(self.cast<Batch&>().leaf_slot_, self); })
      .def_property_readonly("new_node", [](py::object self) { return view(self.cast<Batch&>().new_node_, self); })
      .def_property_readonly("needs_eval",
                             [](py::object self) { return view(self.cast<Batch&>().needs_eval_, self).view("bool"); })
      .def_property_readonly("parent_chance",
                             [](py::object self) { return view(self.cast<Batch&>().parent_chance_, self).view("bool"); })
      .def_property_readonly("leaf_parent_row",
                             [](py::object self) { return view(self.cast<Batch&>().leaf_parent_row_, self); })
      .def_property_readonly("new_node_row",
                             [](py::object self) { return view(self.cast<Batch&>().new_node_row_, self); })
      .def_property_readonly("depth", [](py::object self) { return view(self.cast<Batch&>().depth_, self); })
      .def_property_readonly("batch", &Batch::batch)
      .def_property_readonly("width", &Batch::width);
}
