// The compiled kernels of wbc, one Python extension module: `_wbc_kernels`.
//
// Each kernel lives next to the Python module whose math it implements and registers its
// classes here. The module is top-level (not inside the wbc package) so that a checkout on
// sys.path and an installed wheel find the same compiled module.

#include <boost/python.hpp>
#include <eigenpy/config.hpp>
#include <eigenpy/eigenpy.hpp>
#include <pinocchio/config.hpp>

void wbc_expose_momentum_balance();
void wbc_expose_contact_step();

BOOST_PYTHON_MODULE(_wbc_kernels)
{
  eigenpy::enableEigenPy();
  boost::python::scope().attr("__doc__") =
    "Compiled kernels of wbc (built by CMake at install; see wbc/kernels.py).";
  // The versions compiled against: wbc.kernels refuses the module if the running ones differ
  // (their C++ classes would not match).
  boost::python::scope().attr("pinocchio_version") = PINOCCHIO_VERSION;
  boost::python::scope().attr("eigenpy_version") = EIGENPY_VERSION;
  wbc_expose_momentum_balance();
  wbc_expose_contact_step();
}
