/* One control step of the SIMBICON policy (simbicon.py documents it): the state
 * machine, the pelvis's heading-frame orientation, the balance feedback and the P
 * torque of every actuated DoF.
 *
 * It runs at every control step of every controller episode. It is the same IEEE
 * double operations, in the same order, and the same libm calls as the Python form
 * it replaces (built with -ffp-contract=off, so no fused multiply-add): an episode is
 * the same bit for bit. */

#include "_act_args.h"
#include "_pelvis.h"
#include <math.h>
#include <stddef.h>
#include <structmember.h>

/* The order of SimbiconCore's `params` (simbicon.CORE_PARAMS names them). */
enum {
    P_STEP_TIME,
    P_MIN_PHASE,
    P_KNEE_SWITCH,
    P_SWING_HIP_BASE,
    P_SWING_HIP_CD,
    P_SWING_HIP_CV,
    P_LATERAL_BASE,
    P_LATERAL_CD,
    P_LATERAL_CV,
    P_SWING_HIP_KP,
    P_TORSO_KP,
    P_PELVIS_PITCH,
    P_SWING_FOOT_PITCH,
    K_SWING_HIP_TWIST,
    K_STANCE_HIP_TWIST,
    K_SWING_ANKLE_PITCH,
    K_SWING_ANKLE_ROLL,
    K_STANCE_ANKLE_ROLL,
    N_PARAMS
};

#define LEG_DOFS 10 /* hip flex, abd, twist, knee, ankle pitch, roll, shoulder flex, abd, twist, elbow */
#define MAX_FIXED 32
#define LEFT 0

typedef struct {
    int n;
    int dof[MAX_FIXED];
    double kp[MAX_FIXED], target[MAX_FIXED];
} Fixed;

typedef struct {
    PyObject_HEAD
    int dofs;
    double dt;
    double p[N_PARAMS];
    int legs[2][LEG_DOFS];
    Fixed fixed[2][2]; /* [stance][early] */
    /* the state machine */
    int stance;
    double phase;
    int lifted;
    int steps;
} SimbiconCore;

static int check_dof(int i, int dofs, const char *what) {
    if (i < 0 || i >= dofs) {
        PyErr_Format(PyExc_ValueError, "%s: DoF index %d outside 0..%d", what, i, dofs - 1);
        return -1;
    }
    return 0;
}

static int read_fixed(PyObject *rows, int dofs, Fixed *f) {
    PyObject *seq = PySequence_Fast(rows, "fixed: expected a sequence of (dof, kp, target)");
    if (seq == NULL) return -1;
    Py_ssize_t n = PySequence_Fast_GET_SIZE(seq);
    if (n > MAX_FIXED) {
        Py_DECREF(seq);
        PyErr_Format(PyExc_ValueError, "fixed: at most %d servos, got %zd", MAX_FIXED, n);
        return -1;
    }
    for (Py_ssize_t k = 0; k < n; k++) {
        if (!PyArg_ParseTuple(PySequence_Fast_GET_ITEM(seq, k), "idd", &f->dof[k], &f->kp[k], &f->target[k]) ||
            check_dof(f->dof[k], dofs, "fixed") < 0) {
            Py_DECREF(seq);
            return -1;
        }
    }
    f->n = (int)n;
    Py_DECREF(seq);
    return 0;
}

/* SimbiconCore(dofs, dt, params, legs, fixed): params in CORE_PARAMS order, legs the
 * 2 x 10 DoF indices per side, fixed[stance][early] the (dof, kp, target) rows. */
static int SimbiconCore_init(SimbiconCore *self, PyObject *args, PyObject *kwds) {
    static char *kwlist[] = {"dofs", "dt", "params", "legs", "fixed", NULL};
    PyObject *params, *legs, *fixed;
    if (!PyArg_ParseTupleAndKeywords(args, kwds, "idOOO", kwlist, &self->dofs, &self->dt, &params, &legs, &fixed))
        return -1;
    PyObject *seq = PySequence_Fast(params, "params: expected a sequence of floats");
    if (seq == NULL) return -1;
    if (PySequence_Fast_GET_SIZE(seq) != N_PARAMS) {
        PyErr_Format(PyExc_ValueError, "params: expected %d values, got %zd", N_PARAMS, PySequence_Fast_GET_SIZE(seq));
        Py_DECREF(seq);
        return -1;
    }
    for (int k = 0; k < N_PARAMS; k++) {
        self->p[k] = PyFloat_AsDouble(PySequence_Fast_GET_ITEM(seq, k));
        if (self->p[k] == -1.0 && PyErr_Occurred()) {
            Py_DECREF(seq);
            return -1;
        }
    }
    Py_DECREF(seq);
    for (int s = 0; s < 2; s++) {
        PyObject *leg = PySequence_GetItem(legs, s);
        if (leg == NULL) return -1;
        for (int k = 0; k < LEG_DOFS; k++) {
            PyObject *item = PySequence_GetItem(leg, k);
            if (item == NULL) {
                Py_DECREF(leg);
                return -1;
            }
            long i = PyLong_AsLong(item);
            Py_DECREF(item);
            if ((i == -1 && PyErr_Occurred()) || check_dof((int)i, self->dofs, "legs") < 0) {
                Py_DECREF(leg);
                return -1;
            }
            self->legs[s][k] = (int)i;
        }
        Py_DECREF(leg);
        for (int early = 0; early < 2; early++) {
            PyObject *per_stance = PySequence_GetItem(fixed, s);
            if (per_stance == NULL) return -1;
            PyObject *rows = PySequence_GetItem(per_stance, early);
            Py_DECREF(per_stance);
            if (rows == NULL) return -1;
            int bad = read_fixed(rows, self->dofs, &self->fixed[s][early]);
            Py_DECREF(rows);
            if (bad < 0) return -1;
        }
    }
    self->stance = 1;
    self->phase = 0.0;
    self->lifted = 0;
    self->steps = 0;
    return 0;
}

/* act(q, com, com_vel, foot_l, foot_r, contact_l, contact_r, p_torque) -> switched */
static PyObject *SimbiconCore_act(SimbiconCore *self, PyObject *const *args, Py_ssize_t nargs) {
    ActArgs a;
    if (get_act_args(args, nargs, self->dofs, &a) < 0) return NULL;
    const int *contact = a.contact;
    const double *q = a.q.buf, *com = a.com.buf, *com_vel = a.com_vel.buf;
    double *pt = a.p_torque.buf;
    const double *p = self->p;
    double T = p[P_STEP_TIME];

    /* ---- state machine */
    self->phase += self->dt;
    int swing = 1 - self->stance;
    int switched = 0;
    if (!contact[swing]) self->lifted = 1;
    if ((self->lifted && contact[swing] && self->phase >= p[P_MIN_PHASE] * T) || self->phase >= 2.0 * T) {
        int old = self->stance;
        self->stance = swing;
        swing = old;
        self->phase = 0.0;
        self->lifted = 0;
        self->steps += 1;
        switched = 1;
    }
    int early = self->phase < p[P_KNEE_SWITCH] * T;
    const int *st = self->legs[self->stance], *sw = self->legs[swing];
    double side = swing == LEFT ? 1.0 : -1.0;

    /* ---- pelvis orientation in the heading frame */
    Heading hd = pelvis_heading(q);
    double yaw = hd.yaw, cy = hd.cy, sy = hd.sy, pitch = hd.pitch, roll = hd.roll;

    /* ---- centre of mass against the stance foot, heading frame */
    const double *foot = self->stance == LEFT ? (const double *)a.foot_l.buf : (const double *)a.foot_r.buf;
    double dx = com[0] - foot[0], dy = com[1] - foot[1];
    double d_fwd = cy * dx + sy * dy;
    double d_lat = (-sy * dx + cy * dy) * side;
    double v_fwd = cy * com_vel[0] + sy * com_vel[1];
    double v_lat = (-sy * com_vel[0] + cy * com_vel[1]) * side;

    /* ---- swing hip: world-frame thigh angles with SIMBICON's balance feedback */
    double hip_kp = p[P_SWING_HIP_KP];
    double fwd = p[P_SWING_HIP_BASE] + p[P_SWING_HIP_CD] * d_fwd + p[P_SWING_HIP_CV] * v_fwd;
    double out = p[P_LATERAL_BASE] + p[P_LATERAL_CD] * d_lat + p[P_LATERAL_CV] * v_lat;
    pt[sw[0]] = hip_kp * (-fwd - pitch - q[sw[0]]);
    pt[sw[1]] = hip_kp * (roll - side * out - q[sw[1]]);
    pt[sw[2]] = -p[K_SWING_HIP_TWIST] * q[sw[2]];

    /* ---- stance hip: pelvis pitch, roll and yaw in world (the servo subtracts the swing hip's torque) */
    double tkp = p[P_TORSO_KP];
    pt[st[0]] = tkp * (pitch - p[P_PELVIS_PITCH]);
    pt[st[1]] = -tkp * roll;
    pt[st[2]] = p[K_STANCE_HIP_TWIST] * yaw;

    /* ---- ankles whose targets follow the body */
    int i = sw[4];
    pt[i] = p[K_SWING_ANKLE_PITCH] * (p[P_SWING_FOOT_PITCH] - pitch - q[sw[0]] - q[sw[3]] - q[i]);
    i = sw[5];
    pt[i] = p[K_SWING_ANKLE_ROLL] * (q[sw[1]] - roll - q[i]);
    i = st[5];
    pt[i] = p[K_STANCE_ANKLE_ROLL] * (q[st[1]] - roll - q[i]);

    /* ---- knees, stance ankle pitch, waist and arms: fixed targets of this stance and phase */
    const Fixed *f = &self->fixed[self->stance][early];
    for (int k = 0; k < f->n; k++) pt[f->dof[k]] = f->kp[k] * (f->target[k] - q[f->dof[k]]);

    release_act_args(&a);
    return PyBool_FromLong(switched);
}

static PyMethodDef SimbiconCore_methods[] = {
    {"act", (PyCFunction)(void (*)(void))SimbiconCore_act, METH_FASTCALL,
     "act(q, com, com_vel, foot_l, foot_r, contact_l, contact_r, p_torque) -> bool: the P torques of one "
     "control step; True if the stance changed"},
    {NULL, NULL, 0, NULL},
};

static PyMemberDef SimbiconCore_members[] = {
    {"stance", T_INT, offsetof(SimbiconCore, stance), 0, "the stance leg: 0 left, 1 right"},
    {"phase", T_DOUBLE, offsetof(SimbiconCore, phase), 0, "s since the step began"},
    {"lifted", T_INT, offsetof(SimbiconCore, lifted), 0, "1 once the swing foot has left the ground"},
    {"steps", T_INT, offsetof(SimbiconCore, steps), 0, "steps completed"},
    {NULL, 0, 0, 0, NULL},
};

static PyTypeObject SimbiconCoreType = {
    PyVarObject_HEAD_INIT(NULL, 0).tp_name = "npc_ga.sim.controller._simbicon.SimbiconCore",
    .tp_basicsize = sizeof(SimbiconCore),
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_doc = "SimbiconCore(dofs, dt, params, legs, fixed): one control step of simbicon.py's policy.",
    .tp_new = PyType_GenericNew,
    .tp_init = (initproc)SimbiconCore_init,
    .tp_methods = SimbiconCore_methods,
    .tp_members = SimbiconCore_members,
};

static struct PyModuleDef simbicon_module = {
    PyModuleDef_HEAD_INIT,
    .m_name = "_simbicon",
    .m_doc = "The control step of npc_ga.sim.controller.simbicon, compiled.",
    .m_size = -1,
};

PyMODINIT_FUNC PyInit__simbicon(void) {
    if (PyType_Ready(&SimbiconCoreType) < 0) return NULL;
    PyObject *m = PyModule_Create(&simbicon_module);
    if (m == NULL) return NULL;
    Py_INCREF(&SimbiconCoreType);
    if (PyModule_AddObject(m, "SimbiconCore", (PyObject *)&SimbiconCoreType) < 0) {
        Py_DECREF(&SimbiconCoreType);
        Py_DECREF(m);
        return NULL;
    }
    PyModule_AddIntConstant(m, "N_PARAMS", N_PARAMS);
    return m;
}
