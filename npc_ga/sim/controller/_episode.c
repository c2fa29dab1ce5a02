/* The per-control-step bookkeeping of a controller episode (runner.py documents it):
 * the blow-up, fall and flight checks on the generalized state, the torso's tilt,
 * and the reward of reward.py summed over the steps acted.
 *
 * Between DART's steps, every Python operation of the episode loop is paid again in
 * cache misses; one call here replaces some twenty. The arithmetic is the same IEEE
 * double operations in the same order, and the same libm calls, as runner.py's
 * torso_cos_tilt and reward.py's Reward.step (built with -ffp-contract=off): the
 * same episodes bit for bit. The blow-up test sums |q|^2 and |v|^2 in index order
 * where numpy's dot may not; it only decides whether a state far beyond any
 * physical one (MAX_POSITION_NORM, max_speed) is one. */

#include "_buffers.h"
#include "_pelvis.h"
#include <math.h>
#include <stddef.h>
#include <structmember.h>

/* observe()'s answers */
#define OK 0
#define UNSTABLE 1
#define FALL 2
#define FLIGHT 3

typedef struct {
    PyObject_HEAD
    int dofs;
    /* end conditions */
    double max_v2, max_q2, fall_height, flight_height, cos_fall;
    /* Reward's weights, already times control_dt */
    double target, progress, track, alive, upright, effort;
    /* the episode so far */
    double total, min_cos, last_x;
    /* the last state observed, committed by reward() once the step is acted */
    double cos_tilt, x;
} EpisodeKernel;

/* EpisodeKernel(dofs, max_v2, max_q2, fall_height, flight_height, cos_fall,
 *               target, progress, track, alive, upright, effort) */
static int EpisodeKernel_init(EpisodeKernel *self, PyObject *args, PyObject *kwds) {
    static char *kwlist[] = {"dofs",   "max_v2",   "max_q2", "fall_height", "flight_height", "cos_fall", "target",
                             "progress", "track", "alive",  "upright",     "effort",        NULL};
    if (!PyArg_ParseTupleAndKeywords(args, kwds, "iddddddddddd", kwlist, &self->dofs, &self->max_v2, &self->max_q2,
                                     &self->fall_height, &self->flight_height, &self->cos_fall, &self->target,
                                     &self->progress, &self->track, &self->alive, &self->upright, &self->effort))
        return -1;
    if (self->dofs < 9) {
        PyErr_Format(PyExc_ValueError, "dofs: expected at least 9 (root and waist), got %d", self->dofs);
        return -1;
    }
    self->total = 0.0;
    self->min_cos = 1.0;
    self->last_x = self->x = 0.0;
    self->cos_tilt = 1.0;
    return 0;
}

/* reset(x0): a new episode starting with the pelvis at x0 */
static PyObject *EpisodeKernel_reset(EpisodeKernel *self, PyObject *x0) {
    double x = PyFloat_AsDouble(x0);
    if (x == -1.0 && PyErr_Occurred()) return NULL;
    self->total = 0.0;
    self->min_cos = 1.0;
    self->last_x = self->x = x;
    self->cos_tilt = 1.0;
    Py_RETURN_NONE;
}

/* The cosine of the torso's angle from vertical: runner.torso_cos_tilt. */
static double torso_cos_tilt(const double *q) {
    PelvisRotation r = pelvis_rotation(q);
    double a = q[6], b = q[7];
    double cb = cos(b);
    return r.r20 * cb * sin(a) + r.r21 * sin(b) + r.r22 * cb * cos(a);
}

/* observe(q, v) -> OK, UNSTABLE, FALL or FLIGHT, from the state alone (contacts are the caller's) */
static PyObject *EpisodeKernel_observe(EpisodeKernel *self, PyObject *const *args, Py_ssize_t nargs) {
    if (nargs != 2) {
        PyErr_SetString(PyExc_TypeError, "observe(q, v) takes 2 arguments");
        return NULL;
    }
    Py_buffer bq, bv;
    if (get_doubles(args[0], self->dofs, &bq, "q", 0, 0) < 0) return NULL;
    if (get_doubles(args[1], self->dofs, &bv, "v", 0, 0) < 0) {
        PyBuffer_Release(&bq);
        return NULL;
    }
    const double *q = bq.buf, *v = bv.buf;
    double qq = 0.0, vv = 0.0;
    for (int i = 0; i < self->dofs; i++) {
        qq += q[i] * q[i];
        vv += v[i] * v[i];
    }
    long code = OK;
    if (!(vv < self->max_v2 && qq < self->max_q2)) {
        code = UNSTABLE;
    } else {
        double z = q[5];
        self->cos_tilt = torso_cos_tilt(q);
        self->x = q[3];
        if (z < self->fall_height || self->cos_tilt < self->cos_fall)
            code = FALL;
        else if (z > self->flight_height)
            code = FLIGHT;
    }
    PyBuffer_Release(&bv);
    PyBuffer_Release(&bq);
    return PyLong_FromLong(code);
}

/* reward(com_vel, effort, grounded): the step observed last was acted; add its reward */
static PyObject *EpisodeKernel_reward(EpisodeKernel *self, PyObject *const *args, Py_ssize_t nargs) {
    if (nargs != 3) {
        PyErr_SetString(PyExc_TypeError, "reward(com_vel, effort, grounded) takes 3 arguments");
        return NULL;
    }
    Py_buffer bv;
    if (get_doubles(args[0], 1, &bv, "com_vel", 0, 0) < 0) return NULL;
    double speed = ((const double *)bv.buf)[0];
    PyBuffer_Release(&bv);
    double effort = PyFloat_AsDouble(args[1]);
    if (effort == -1.0 && PyErr_Occurred()) return NULL;
    int grounded = PyObject_IsTrue(args[2]);
    if (grounded < 0) return NULL;

    double cos_tilt = self->cos_tilt;
    if (cos_tilt < self->min_cos) self->min_cos = cos_tilt;
    self->last_x = self->x;
    double tilt = acos(cos_tilt < 1.0 ? cos_tilt : 1.0);
    /* reward.Reward.step */
    double r = -self->upright * tilt * tilt - self->effort * effort;
    if (grounded) {
        double err = speed - self->target;
        r += self->progress * (speed < self->target ? speed : self->target) - self->track * err * err + self->alive;
    }
    self->total += r;
    Py_RETURN_NONE;
}

static PyMethodDef EpisodeKernel_methods[] = {
    {"reset", (PyCFunction)EpisodeKernel_reset, METH_O, "reset(x0): a new episode, the pelvis at x0"},
    {"observe", (PyCFunction)(void (*)(void))EpisodeKernel_observe, METH_FASTCALL,
     "observe(q, v) -> int: OK, UNSTABLE, FALL or FLIGHT from the state"},
    {"reward", (PyCFunction)(void (*)(void))EpisodeKernel_reward, METH_FASTCALL,
     "reward(com_vel, effort, grounded): the last step observed was acted: add its reward"},
    {NULL, NULL, 0, NULL},
};

static PyMemberDef EpisodeKernel_members[] = {
    {"total", T_DOUBLE, offsetof(EpisodeKernel, total), READONLY, "the reward summed over the steps acted"},
    {"min_cos", T_DOUBLE, offsetof(EpisodeKernel, min_cos), READONLY, "the smallest cos(torso tilt) acted"},
    {"last_x", T_DOUBLE, offsetof(EpisodeKernel, last_x), READONLY, "the pelvis's x at the last step acted"},
    {"cos_tilt", T_DOUBLE, offsetof(EpisodeKernel, cos_tilt), READONLY, "cos(torso tilt) of the last state observed"},
    {NULL, 0, 0, 0, NULL},
};

static PyTypeObject EpisodeKernelType = {
    PyVarObject_HEAD_INIT(NULL, 0).tp_name = "npc_ga.sim.controller._episode.EpisodeKernel",
    .tp_basicsize = sizeof(EpisodeKernel),
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_doc = "EpisodeKernel(dofs, max_v2, max_q2, fall_height, flight_height, cos_fall, target, progress, track, "
              "alive, upright, effort): the end checks and reward of runner.py's episode loop.",
    .tp_new = PyType_GenericNew,
    .tp_init = (initproc)EpisodeKernel_init,
    .tp_methods = EpisodeKernel_methods,
    .tp_members = EpisodeKernel_members,
};

static struct PyModuleDef episode_module = {
    PyModuleDef_HEAD_INIT,
    .m_name = "_episode",
    .m_doc = "The end checks and reward of npc_ga.sim.controller.runner's episode loop, compiled.",
    .m_size = -1,
};

PyMODINIT_FUNC PyInit__episode(void) {
    if (PyType_Ready(&EpisodeKernelType) < 0) return NULL;
    PyObject *m = PyModule_Create(&episode_module);
    if (m == NULL) return NULL;
    Py_INCREF(&EpisodeKernelType);
    if (PyModule_AddObject(m, "EpisodeKernel", (PyObject *)&EpisodeKernelType) < 0) {
        Py_DECREF(&EpisodeKernelType);
        Py_DECREF(m);
        return NULL;
    }
    PyModule_AddIntConstant(m, "OK", OK);
    PyModule_AddIntConstant(m, "UNSTABLE", UNSTABLE);
    PyModule_AddIntConstant(m, "FALL", FALL);
    PyModule_AddIntConstant(m, "FLIGHT", FLIGHT);
    return m;
}
