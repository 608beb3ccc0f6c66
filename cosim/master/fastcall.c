/* One call from Python into the kernel for Session.advance, without ctypes' cost per call
 * (argument conversion, releasing the GIL: about 0.5 us of a 1-2 us step). Built like the
 * kernel, at first use, by cosim/master/fastcall.py; where it cannot be built, ctypes is used.
 *
 *   advance_to(kernel_advance address, KPlan address, offset of k_stop, k_stop) -> code
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>

typedef int (*advance_fn)(void *);

static PyObject *advance_to(PyObject *self, PyObject *const *args, Py_ssize_t n) {
    void *fn, *plan;
    Py_ssize_t off;
    long long k;
    (void)self;
    if (n != 4) {
        PyErr_SetString(PyExc_TypeError, "advance_to(fn, plan, offset, k_stop)");
        return NULL;
    }
    fn = PyLong_AsVoidPtr(args[0]);
    plan = PyLong_AsVoidPtr(args[1]);
    off = PyLong_AsSsize_t(args[2]);
    k = PyLong_AsLongLong(args[3]);
    if (PyErr_Occurred()) return NULL;
    if (!fn || !plan || off < 0) {
        PyErr_SetString(PyExc_ValueError, "advance_to: null pointer or negative offset");
        return NULL;
    }
    *(long long *)((char *)plan + off) = k;
    return PyLong_FromLong(((advance_fn)fn)(plan));
}

static PyMethodDef methods[] = {
    {"advance_to", (PyCFunction)(void (*)(void))advance_to, METH_FASTCALL,
     "set KPlan.k_stop and call kernel_advance"},
    {NULL, NULL, 0, NULL}};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_cosim_fastcall", NULL, -1, methods};

PyMODINIT_FUNC PyInit__cosim_fastcall(void) { return PyModule_Create(&module); }
