/* One control step of the neural-network policy (mlp.py documents it): the
 * observation, the two layers and the P torque of every actuated DoF.
 *
 * It runs at every control step of every controller episode of the family, so it
 * is compiled: in numpy the same step costs some twenty small array calls. Its
 * sums run in index order, with no fused multiply-add (-ffp-contract=off), so an
 * episode is the same bit for bit in every process. */

#include "_act_args.h"
#include "_pelvis.h"
#include <math.h>
#include <stddef.h>
#include <structmember.h>

#define N_IN 18  /* mlp.INPUTS */
#define MAX_HIDDEN 64
#define MAX_OUT 16
#define MAX_FIXED 32
#define N_SENSED 4 /* hip flex l, r, knee l, r */
#define RATE_SCALE 0.3
#define OFFSET_SCALE 3.0
#define TWO_PI 6.283185307179586

typedef struct {
    PyObject_HEAD
    int dofs, hidden, outputs, n_fixed;
    double dt, omega;
    double w1[MAX_HIDDEN][N_IN], b1[MAX_HIDDEN];
    double w2[MAX_OUT][MAX_HIDDEN], b2[MAX_OUT];
    int out_dof[MAX_OUT];
    double centre[MAX_OUT], amplitude[MAX_OUT], kp_out[MAX_OUT], floor_[MAX_OUT];
    int fixed_dof[MAX_FIXED];
    double fixed_kp[MAX_FIXED], fixed_target[MAX_FIXED];
    int sensed[N_SENSED];
    double x[N_IN]; /* the last observation, for inspection and tests */
    /* episode state */
    double t, last_pitch, last_roll;
    int have_last, up[2], steps;
} MlpCore;

/* Read a sequence of n floats into out. */
static int read_doubles(PyObject *o, int n, double *out, const char *what) {
    PyObject *seq = PySequence_Fast(o, what);
    if (seq == NULL) return -1;
    if (PySequence_Fast_GET_SIZE(seq) != n) {
        PyErr_Format(PyExc_ValueError, "%s: expected %d values, got %zd", what, n, PySequence_Fast_GET_SIZE(seq));
        Py_DECREF(seq);
        return -1;
    }
    for (int k = 0; k < n; k++) {
        out[k] = PyFloat_AsDouble(PySequence_Fast_GET_ITEM(seq, k));
        if (out[k] == -1.0 && PyErr_Occurred()) {
            Py_DECREF(seq);
            return -1;
        }
    }
    Py_DECREF(seq);
    return 0;
}

/* Read a sequence of n DoF indices, each in 0..dofs-1, into out. */
static int read_dofs(PyObject *o, int n, int dofs, int *out, const char *what) {
    PyObject *seq = PySequence_Fast(o, what);
    if (seq == NULL) return -1;
    if (PySequence_Fast_GET_SIZE(seq) != n) {
        PyErr_Format(PyExc_ValueError, "%s: expected %d DoF indices, got %zd", what, n, PySequence_Fast_GET_SIZE(seq));
        Py_DECREF(seq);
        return -1;
    }
    for (int k = 0; k < n; k++) {
        long i = PyLong_AsLong(PySequence_Fast_GET_ITEM(seq, k));
        if (i == -1 && PyErr_Occurred()) {
            Py_DECREF(seq);
            return -1;
        }
        if (i < 0 || i >= dofs) {
            PyErr_Format(PyExc_ValueError, "%s: DoF index %ld outside 0..%d", what, i, dofs - 1);
            Py_DECREF(seq);
            return -1;
        }
        out[k] = (int)i;
    }
    Py_DECREF(seq);
    return 0;
}

/* MlpCore(dofs, dt, period, w1, b1, w2, b2, out_dofs, centre, amplitude, kp_out, floor,
 *         fixed_dofs, fixed_kp, fixed_target, sensed): w1 the hidden x 18 weights row by
 * row, w2 the outputs x hidden ones; every other argument one value per row. */
static int MlpCore_init(MlpCore *self, PyObject *args, PyObject *kwds) {
    static char *kwlist[] = {"dofs",   "dt",        "period", "w1",         "b1",       "w2",           "b2",     "out_dofs",
                             "centre", "amplitude", "kp_out", "floor",      "fixed_dofs", "fixed_kp", "fixed_target", "sensed",
                             NULL};
    double period;
    PyObject *w1, *b1, *w2, *b2, *out_dofs, *centre, *amplitude, *kp_out, *floor_, *fixed_dofs, *fixed_kp, *fixed_target,
        *sensed;
    if (!PyArg_ParseTupleAndKeywords(args, kwds, "iddOOOOOOOOOOOOO", kwlist, &self->dofs, &self->dt, &period, &w1, &b1,
                                     &w2, &b2, &out_dofs, &centre, &amplitude, &kp_out, &floor_, &fixed_dofs, &fixed_kp,
                                     &fixed_target, &sensed))
        return -1;
    if (!(period > 0.0) || !(self->dt > 0.0)) {
        PyErr_SetString(PyExc_ValueError, "period and dt: expected positive numbers");
        return -1;
    }
    Py_ssize_t hidden = PySequence_Size(b1), outputs = PySequence_Size(b2), n_fixed = PySequence_Size(fixed_dofs);
    if (hidden < 0 || outputs < 0 || n_fixed < 0) return -1;
    if (hidden < 1 || hidden > MAX_HIDDEN || outputs < 1 || outputs > MAX_OUT || n_fixed > MAX_FIXED) {
        PyErr_Format(PyExc_ValueError, "b1, b2, fixed_dofs: expected 1..%d hidden units, 1..%d outputs, <= %d fixed",
                     MAX_HIDDEN, MAX_OUT, MAX_FIXED);
        return -1;
    }
    self->hidden = (int)hidden, self->outputs = (int)outputs, self->n_fixed = (int)n_fixed;
    self->omega = TWO_PI / period;
    double buf[MAX_HIDDEN * N_IN > MAX_OUT * MAX_HIDDEN ? MAX_HIDDEN * N_IN : MAX_OUT * MAX_HIDDEN];
    if (read_doubles(w1, self->hidden * N_IN, buf, "w1") < 0) return -1;
    for (int j = 0; j < self->hidden; j++)
        for (int i = 0; i < N_IN; i++) self->w1[j][i] = buf[j * N_IN + i];
    if (read_doubles(w2, self->outputs * self->hidden, buf, "w2") < 0) return -1;
    for (int o = 0; o < self->outputs; o++)
        for (int j = 0; j < self->hidden; j++) self->w2[o][j] = buf[o * self->hidden + j];
    if (read_doubles(b1, self->hidden, self->b1, "b1") < 0 || read_doubles(b2, self->outputs, self->b2, "b2") < 0 ||
        read_dofs(out_dofs, self->outputs, self->dofs, self->out_dof, "out_dofs") < 0 ||
        read_doubles(centre, self->outputs, self->centre, "centre") < 0 ||
        read_doubles(amplitude, self->outputs, self->amplitude, "amplitude") < 0 ||
        read_doubles(kp_out, self->outputs, self->kp_out, "kp_out") < 0 ||
        read_doubles(floor_, self->outputs, self->floor_, "floor") < 0 ||
        read_dofs(fixed_dofs, self->n_fixed, self->dofs, self->fixed_dof, "fixed_dofs") < 0 ||
        read_doubles(fixed_kp, self->n_fixed, self->fixed_kp, "fixed_kp") < 0 ||
        read_doubles(fixed_target, self->n_fixed, self->fixed_target, "fixed_target") < 0 ||
        read_dofs(sensed, N_SENSED, self->dofs, self->sensed, "sensed") < 0)
        return -1;
    self->t = 0.0, self->have_last = 0, self->up[0] = self->up[1] = 0, self->steps = 0;
    return 0;
}

/* act(q, com, com_vel, foot_l, foot_r, contact_l, contact_r, p_torque) -> False */
static PyObject *MlpCore_act(MlpCore *self, PyObject *const *args, Py_ssize_t nargs) {
    ActArgs a;
    if (get_act_args(args, nargs, self->dofs, &a) < 0) return NULL;
    const int *contact = a.contact;
    const double *q = a.q.buf, *com = a.com.buf, *cv = a.com_vel.buf;
    const double *feet[2] = {a.foot_l.buf, a.foot_r.buf};
    double *pt = a.p_torque.buf, *x = self->x;

    /* ---- pelvis orientation in the heading frame */
    Heading hd = pelvis_heading(q);
    double cy = hd.cy, sy = hd.sy, pitch = hd.pitch, roll = hd.roll;
    if (!self->have_last) { /* the first step of an episode: at rest as far as it can tell */
        self->last_pitch = pitch, self->last_roll = roll, self->have_last = 1;
    }

    /* ---- the observation, mlp.INPUTS order */
    x[0] = pitch;
    x[1] = roll;
    x[2] = RATE_SCALE * (pitch - self->last_pitch) / self->dt;
    x[3] = RATE_SCALE * (roll - self->last_roll) / self->dt;
    self->last_pitch = pitch, self->last_roll = roll;
    x[4] = cy * cv[0] + sy * cv[1];
    x[5] = -sy * cv[0] + cy * cv[1];
    for (int f = 0; f < 2; f++) {
        double dx = com[0] - feet[f][0], dy = com[1] - feet[f][1];
        x[6 + 2 * f] = OFFSET_SCALE * (cy * dx + sy * dy);
        x[7 + 2 * f] = OFFSET_SCALE * (-sy * dx + cy * dy);
    }
    x[10] = contact[0] ? 1.0 : 0.0;
    x[11] = contact[1] ? 1.0 : 0.0;
    double phase = self->omega * self->t;
    x[12] = sin(phase);
    x[13] = cos(phase);
    for (int k = 0; k < N_SENSED; k++) x[14 + k] = q[self->sensed[k]];

    /* ---- the network and the P torques */
    double h[MAX_HIDDEN];
    for (int j = 0; j < self->hidden; j++) {
        double a = self->b1[j];
        for (int i = 0; i < N_IN; i++) a += self->w1[j][i] * x[i];
        h[j] = tanh(a);
    }
    for (int o = 0; o < self->outputs; o++) {
        double a = self->b2[o];
        for (int j = 0; j < self->hidden; j++) a += self->w2[o][j] * h[j];
        double target = self->centre[o] + self->amplitude[o] * tanh(a);
        if (target < self->floor_[o]) target = self->floor_[o];
        int d = self->out_dof[o];
        pt[d] = self->kp_out[o] * (target - q[d]);
    }
    for (int k = 0; k < self->n_fixed; k++) {
        int d = self->fixed_dof[k];
        pt[d] = self->fixed_kp[k] * (self->fixed_target[k] - q[d]);
    }

    /* ---- touchdowns: a foot that lands after a control step in the air */
    for (int f = 0; f < 2; f++) {
        if (contact[f] && self->up[f]) self->steps += 1;
        self->up[f] = !contact[f];
    }
    self->t += self->dt;

    release_act_args(&a);
    Py_RETURN_FALSE;
}

static PyObject *MlpCore_reset(MlpCore *self, PyObject *Py_UNUSED(ignored)) {
    self->t = 0.0, self->have_last = 0, self->up[0] = self->up[1] = 0, self->steps = 0;
    Py_RETURN_NONE;
}

static PyObject *MlpCore_observation(MlpCore *self, PyObject *Py_UNUSED(ignored)) {
    PyObject *out = PyTuple_New(N_IN);
    if (out == NULL) return NULL;
    for (int i = 0; i < N_IN; i++) {
        PyObject *v = PyFloat_FromDouble(self->x[i]);
        if (v == NULL) {
            Py_DECREF(out);
            return NULL;
        }
        PyTuple_SET_ITEM(out, i, v);
    }
    return out;
}

static PyMethodDef MlpCore_methods[] = {
    {"act", (PyCFunction)(void (*)(void))MlpCore_act, METH_FASTCALL,
     "act(q, com, com_vel, foot_l, foot_r, contact_l, contact_r, p_torque) -> False: the P torques of one "
     "control step (the gains never change)"},
    {"reset", (PyCFunction)MlpCore_reset, METH_NOARGS, "start a new episode: clock 0, no touchdowns"},
    {"observation", (PyCFunction)MlpCore_observation, METH_NOARGS, "the last step's inputs, mlp.INPUTS order"},
    {NULL, NULL, 0, NULL},
};

static PyMemberDef MlpCore_members[] = {
    {"steps", T_INT, offsetof(MlpCore, steps), READONLY, "touchdowns since reset"},
    {"t", T_DOUBLE, offsetof(MlpCore, t), READONLY, "s of the clock since reset"},
    {NULL, 0, 0, 0, NULL},
};

static PyTypeObject MlpCoreType = {
    PyVarObject_HEAD_INIT(NULL, 0).tp_name = "npc_ga.sim.controller._mlp.MlpCore",
    .tp_basicsize = sizeof(MlpCore),
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_doc = "MlpCore(dofs, dt, period, w1, b1, w2, b2, out_dofs, centre, amplitude, kp_out, floor, fixed_dofs, "
              "fixed_kp, fixed_target, sensed): one control step of mlp.py's policy.",
    .tp_new = PyType_GenericNew,
    .tp_init = (initproc)MlpCore_init,
    .tp_methods = MlpCore_methods,
    .tp_members = MlpCore_members,
};

static struct PyModuleDef mlp_module = {
    PyModuleDef_HEAD_INIT,
    .m_name = "_mlp",
    .m_doc = "The control step of npc_ga.sim.controller.mlp, compiled.",
    .m_size = -1,
};

PyMODINIT_FUNC PyInit__mlp(void) {
    if (PyType_Ready(&MlpCoreType) < 0) return NULL;
    PyObject *m = PyModule_Create(&mlp_module);
    if (m == NULL) return NULL;
    Py_INCREF(&MlpCoreType);
    if (PyModule_AddObject(m, "MlpCore", (PyObject *)&MlpCoreType) < 0) {
        Py_DECREF(&MlpCoreType);
        Py_DECREF(m);
        return NULL;
    }
    return m;
}
