// pybind11 bindings of the search core: numpy arrays in, numpy views out, the GIL released around work.
// Python (zenzero/search/core.py) validates dtypes, shapes and values first and explains what is wrong;
// the checks here only keep a wrong call from touching memory it should not.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <string>

#include "batch.h"

namespace py = pybind11;
using zenzero::Batch;
using zenzero::Params;
using zenzero::Rule;

template <typename T>
using Array = py::array_t<T, py::array::c_style>;

namespace {

void check(const py::array& a, const char* name, std::initializer_list<py::ssize_t> shape) {
  if (a.ndim() != py::ssize_t(shape.size()))
    throw py::value_error(std::string(name) + ": expected " + std::to_string(shape.size()) + " dimensions");
  size_t i = 0;
  for (py::ssize_t s : shape) {
    if (a.shape(i) != s) throw py::value_error(std::string(name) + ": wrong shape");
    ++i;
  }
}

template <typename T>
const T* optional_data(const py::object& obj, const char* name, std::initializer_list<py::ssize_t> shape) {
  if (obj.is_none()) return nullptr;
  auto a = obj.cast<Array<T>>();
  check(a, name, shape);
  return a.data();
}

template <typename T>
py::array view(std::vector<T>& v, py::handle owner) {
  return py::array_t<T>({py::ssize_t(v.size())}, {py::ssize_t(sizeof(T))}, v.data(), owner);
}

}  // namespace

PYBIND11_MODULE(_core, m) {
  m.doc() = "zenzero's batched search trees (see zenzero.search.core for the Python interface)";

  py::class_<Batch>(m, "Batch")
      .def(py::init([](int batch, int width, int num_simulations, double discount, double pb_c_init, double pb_c_base,
                       bool gumbel, int max_considered, double maxvisit_init, double value_scale, bool value_prefix,
                       bool stochastic) {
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
             return new Batch(batch, width, p, stochastic);
           }),
           py::arg("batch"), py::arg("width"), py::arg("num_simulations"), py::arg("discount"), py::arg("pb_c_init"),
           py::arg("pb_c_base"), py::arg("gumbel"), py::arg("max_considered"), py::arg("maxvisit_init"),
           py::arg("value_scale"), py::arg("value_prefix"), py::arg("stochastic"))
      .def(
          "reset",
          [](Batch& self, Array<float> logits, Array<float> values, Array<bool> legal, Array<int8_t> to_play,
             py::object gumbel) {
            py::ssize_t b = self.batch(), w = self.width();
            check(logits, "logits", {b, w});
            check(values, "values", {b});
            check(legal, "legal", {b, w});
            check(to_play, "to_play", {b});
            const float* g = optional_data<float>(gumbel, "gumbel", {b, w});
            py::gil_scoped_release release;
            self.reset(logits.data(), values.data(), reinterpret_cast<const uint8_t*>(legal.data()), to_play.data(), g);
          },
          py::arg("logits").noconvert(), py::arg("values").noconvert(), py::arg("legal").noconvert(),
          py::arg("to_play").noconvert(), py::arg("gumbel") = py::none())
      .def("traverse",
           [](Batch& self) {
             py::gil_scoped_release release;
             self.traverse();
           })
      .def(
          "expand",
          [](Batch& self, Array<float> logits, Array<float> values, Array<float> rewards, py::object legal,
             py::object terminal, py::object reset) {
            py::ssize_t b = self.batch(), w = self.width();
            check(logits, "logits", {b, w});
            check(values, "values", {b});
            check(rewards, "rewards", {b});
            const bool* l = optional_data<bool>(legal, "legal", {b, w});
            const bool* t = optional_data<bool>(terminal, "terminal", {b});
            const bool* r = optional_data<bool>(reset, "reset", {b});
            py::gil_scoped_release release;
            self.expand(logits.data(), values.data(), rewards.data(), reinterpret_cast<const uint8_t*>(l),
                        reinterpret_cast<const uint8_t*>(t), reinterpret_cast<const uint8_t*>(r));
          },
          py::arg("logits").noconvert(), py::arg("values").noconvert(), py::arg("rewards").noconvert(),
          py::arg("legal") = py::none(), py::arg("terminal") = py::none(), py::arg("reset") = py::none())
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
      .def_property_readonly("depth", [](py::object self) { return view(self.cast<Batch&>().depth_, self); })
      .def_property_readonly("batch", &Batch::batch)
      .def_property_readonly("width", &Batch::width);
}
