/* The servo's torque of every physics step (servo.py documents the law):
 *
 *     tau = clip(p - kd * v, lo, hi);  tau[d] = clip(tau[d] - tau[s], -lim, lim) per coupling
 *
 * It runs four times per control step of every controller episode, where numpy's
 * per-call overhead cost more than DART's own step left room for. The arithmetic is
 * the same IEEE double operations in the same order as the numpy form it replaces
 * (built with -ffp-contract=off, so no fused multiply-add), hence bit for bit. */

#include "_buffers.h"

#define MAX_PAIRS 8

typedef struct {
    PyObject_HEAD
    Py_ssize_t n;
    double *kd, *lo, *hi;
    int npairs;
    int dst[MAX_PAIRS], src[MAX_PAIRS];
    double lim[MAX_PAIRS];
    double *scale;         /* per DoF: scaled = tau * scale */
    PyObject *out;         /* the float64 array every call writes and returns */
    Py_buffer out_view;    /* held for the object's life: the array cannot move */
    PyObject *scaled;      /* the float64 array of tau * scale, written by every call */
    Py_buffer scaled_view; /* held likewise */
} ServoKernel;

/* Borrow `o` as n contiguous float64 values; `what` names it in the error. */
static int copy_doubles(PyObject *o, Py_ssize_t n, double *dst, const char *what) {
    Py_buffer view;
    if (get_doubles(o, n, &view, what, 0, 1) < 0) return -1;
    memcpy(dst, view.buf, (size_t)n * sizeof(double));
    PyBuffer_Release(&view);
    return 0;
}

/* ServoKernel(out, scaled, scale): out and scaled are the arrays every call writes,
 * scale the per-DoF factor of scaled = tau * scale; all of the same length. */
static int ServoKernel_init(ServoKernel *self, PyObject *args, PyObject *kwds) {
    PyObject *out, *scaled, *scale;
    static char *kwlist[] = {"out", "scaled", "scale", NULL};
    if (!PyArg_ParseTupleAndKeywords(args, kwds, "OOO", kwlist, &out, &scaled, &scale)) return -1;
    if (self->out != NULL) {
        PyErr_SetString(PyExc_RuntimeError, "ServoKernel is initialised once");
        return -1;
    }
    Py_buffer view;
    if (PyObject_GetBuffer(out, &view, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT | PyBUF_WRITABLE) < 0) return -1;
    if (view.itemsize != 8 || view.format == NULL || strcmp(view.format, "d") != 0 || view.len <= 0) {
        PyBuffer_Release(&view);
        PyErr_SetString(PyExc_ValueError, "out: expected a writable contiguous float64 array");
        return -1;
    }
    Py_ssize_t n = view.len / 8;
    Py_buffer sview;
    if (get_doubles(scaled, n, &sview, "scaled", 1, 1) < 0) {
        PyBuffer_Release(&view);
        return -1;
    }
    self->kd = PyMem_Calloc((size_t)n * 4, sizeof(double));
    if (self->kd == NULL) {
        PyBuffer_Release(&sview);
        PyBuffer_Release(&view);
        PyErr_NoMemory();
        return -1;
    }
    self->n = n;
    self->lo = self->kd + n;
    self->hi = self->lo + n;
    self->scale = self->hi + n;
    if (copy_doubles(scale, n, self->scale, "scale") < 0) {
        PyBuffer_Release(&sview);
        PyBuffer_Release(&view);
        return -1;
    }
    self->out_view = view;
    Py_INCREF(out);
    self->out = out;
    self->scaled_view = sview;
    Py_INCREF(scaled);
    self->scaled = scaled;
    return 0;
}

static void ServoKernel_dealloc(ServoKernel *self) {
    if (self->out != NULL) {
        PyBuffer_Release(&self->out_view);
        Py_DECREF(self->out);
        PyBuffer_Release(&self->scaled_view);
        Py_DECREF(self->scaled);
    }
    PyMem_Free(self->kd);
    Py_TYPE(self)->tp_free((PyObject *)self);
}

/* set(kd, lo, hi, pairs): the gains of a stance; pairs is ((dst, src, lim), ...). */
static PyObject *ServoKernel_set(ServoKernel *self, PyObject *const *args, Py_ssize_t nargs) {
    if (nargs != 4) {
        PyErr_SetString(PyExc_TypeError, "set(kd, lo, hi, pairs) takes 4 arguments");
        return NULL;
    }
    Py_ssize_t n = self->n;
    if (copy_doubles(args[0], n, self->kd, "kd") < 0 || copy_doubles(args[1], n, self->lo, "lo") < 0 ||
        copy_doubles(args[2], n, self->hi, "hi") < 0)
        return NULL;
    PyObject *seq = PySequence_Fast(args[3], "pairs: expected a sequence of (dst, src, lim)");
    if (seq == NULL) return NULL;
    Py_ssize_t np_ = PySequence_Fast_GET_SIZE(seq);
    if (np_ > MAX_PAIRS) {
        Py_DECREF(seq);
        PyErr_Format(PyExc_ValueError, "pairs: at most %d couplings, got %zd", MAX_PAIRS, np_);
        return NULL;
    }
    for (Py_ssize_t i = 0; i < np_; i++) {
        int d, s;
        double lim;
        if (!PyArg_ParseTuple(PySequence_Fast_GET_ITEM(seq, i), "iid", &d, &s, &lim)) {
            Py_DECREF(seq);
            return NULL;
        }
        if (d < 0 || d >= n || s < 0 || s >= n) {
            Py_DECREF(seq);
            PyErr_Format(PyExc_ValueError, "pairs[%zd]: DoF indices (%d, %d) outside 0..%zd", i, d, s, n - 1);
            return NULL;
        }
        self->dst[i] = d;
        self->src[i] = s;
        self->lim[i] = lim;
    }
    self->npairs = (int)np_;
    Py_DECREF(seq);
    Py_RETURN_NONE;
}

/* torques(p, v) -> out: the clipped, coupled torques of one physics step (and scaled). */
static PyObject *ServoKernel_torques(ServoKernel *self, PyObject *const *args, Py_ssize_t nargs) {
    if (nargs != 2) {
        PyErr_SetString(PyExc_TypeError, "torques(p, v) takes 2 arguments");
        return NULL;
    }
    Py_buffer pv, vv;
    Py_ssize_t n = self->n;
    if (get_doubles(args[0], n, &pv, "p", 0, 1) < 0) return NULL;
    if (get_doubles(args[1], n, &vv, "v", 0, 1) < 0) {
        PyBuffer_Release(&pv);
        return NULL;
    }
    const double *p = pv.buf, *v = vv.buf;
    double *tau = self->out_view.buf;
    for (Py_ssize_t i = 0; i < n; i++) {
        double dv = self->kd[i] * v[i];
        double t = p[i] - dv;
        /* numpy's scalar minimum and maximum: NaN stays NaN, +0 stays +0 against -0 */
        t = (t <= self->hi[i] || t != t) ? t : self->hi[i];
        t = (t >= self->lo[i] || t != t) ? t : self->lo[i];
        tau[i] = t;
    }
    for (int k = 0; k < self->npairs; k++) {
        double x = tau[self->dst[k]] - tau[self->src[k]];
        double lim = self->lim[k];
        tau[self->dst[k]] = x > lim ? lim : (x < -lim ? -lim : x);
    }
    double *scaled = self->scaled_view.buf;
    for (Py_ssize_t i = 0; i < n; i++) scaled[i] = tau[i] * self->scale[i];
    PyBuffer_Release(&pv);
    PyBuffer_Release(&vv);
    Py_INCREF(self->out);
    return self->out;
}

static PyMethodDef ServoKernel_methods[] = {
    {"set", (PyCFunction)(void (*)(void))ServoKernel_set, METH_FASTCALL, "set(kd, lo, hi, pairs)"},
    {"torques", (PyCFunction)(void (*)(void))ServoKernel_torques, METH_FASTCALL, "torques(p, v) -> out"},
    {NULL, NULL, 0, NULL},
};

static PyTypeObject ServoKernelType = {
    PyVarObject_HEAD_INIT(NULL, 0).tp_name = "npc_ga.sim.controller._servo.ServoKernel",
    .tp_basicsize = sizeof(ServoKernel),
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_doc = "ServoKernel(out, scaled, scale): the servo law of servo.py over float64 arrays, writing `out` "
              "and `scaled` = out * scale.",
    .tp_new = PyType_GenericNew,
    .tp_init = (initproc)ServoKernel_init,
    .tp_dealloc = (destructor)ServoKernel_dealloc,
    .tp_methods = ServoKernel_methods,
};

static struct PyModuleDef servo_module = {
    PyModuleDef_HEAD_INIT,
    .m_name = "_servo",
    .m_doc = "The servo law of npc_ga.sim.controller.servo, compiled.",
    .m_size = -1,
};

PyMODINIT_FUNC PyInit__servo(void) {
    if (PyType_Ready(&ServoKernelType) < 0) return NULL;
    PyObject *m = PyModule_Create(&servo_module);
    if (m == NULL) return NULL;
    Py_INCREF(&ServoKernelType);
    if (PyModule_AddObject(m, "ServoKernel", (PyObject *)&ServoKernelType) < 0) {
        Py_DECREF(&ServoKernelType);
        Py_DECREF(m);
        return NULL;
    }
    return m;
}
