/*
 * The thinnest hand-written CPython extension around the native-limit cycle (cycle2.c):
 * `step(q0, q1, qd0, qd1)` takes four floats by the vectorcall convention and returns the
 * torque as a 2-tuple, like `phri.Controller.step_scalars`. The benchmark harness builds it
 * (`benches/compare/native.py`), sets its parameters through `phri_ext_params` with ctypes,
 * and times it beside phri's per-call rows: it is the floor of a per-tick call from Python.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include "cycle2.h"

static phri_c_params params;
static phri_c_state state;

/* The module's parameters and state, for ctypes. */
phri_c_params *phri_ext_params(void) { return &params; }
phri_c_state *phri_ext_state(void) { return &state; }

static PyObject *ext_step(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    (void)self;
    if (nargs != 4) {
        PyErr_SetString(PyExc_TypeError, "step: expected 4 floats (q0, q1, qd0, qd1)");
        return NULL;
    }
    double v[4];
    for (int i = 0; i < 4; i++) {
        v[i] = PyFloat_AsDouble(args[i]);
        if (v[i] == -1.0 && PyErr_Occurred())
            return NULL;
    }
    const double q[2] = {v[0], v[1]}, qd[2] = {v[2], v[3]};
    phri_c_step(&params, &state, q, qd);
    PyObject *out = PyTuple_New(2);
    if (out == NULL)
        return NULL;
    PyTuple_SET_ITEM(out, 0, PyFloat_FromDouble(state.tau[0])); /* steals the references */
    PyTuple_SET_ITEM(out, 1, PyFloat_FromDouble(state.tau[1]));
    return out;
}

static PyObject *ext_reset(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    (void)self;
    if (nargs != 4) {
        PyErr_SetString(PyExc_TypeError, "reset: expected 4 floats (q0, q1, qd0, qd1)");
        return NULL;
    }
    double v[4];
    for (int i = 0; i < 4; i++) {
        v[i] = PyFloat_AsDouble(args[i]);
        if (v[i] == -1.0 && PyErr_Occurred())
            return NULL;
    }
    const double q[2] = {v[0], v[1]}, qd[2] = {v[2], v[3]};
    phri_c_reset(&params, &state, q, qd);
    Py_RETURN_NONE;
}

static PyMethodDef methods[] = {
    {"step", (PyCFunction)(void (*)(void))ext_step, METH_FASTCALL, "One tick; the torque."},
    {"reset", (PyCFunction)(void (*)(void))ext_reset, METH_FASTCALL, "Starts over at a state."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_phri_native", NULL, -1, methods};

PyMODINIT_FUNC PyInit__phri_native(void) { return PyModule_Create(&module); }
