/* A policy kernel's act() arguments, borrowed as float64 buffers: one parse, one error text. */
#ifndef NPC_GA_ACT_ARGS_H
#define NPC_GA_ACT_ARGS_H

#include "_buffers.h"

/* The arguments of a policy's act(q, com, com_vel, foot_l, foot_r, contact_l, contact_r,
 * p_torque), borrowed: q and p_torque dofs float64 values (p_torque writable), the
 * others 3. Release them with release_act_args once get_act_args returned 0. */
typedef struct {
    Py_buffer q, com, com_vel, foot_l, foot_r, p_torque;
    int contact[2];
} ActArgs;

static int get_act_args(PyObject *const *args, Py_ssize_t nargs, Py_ssize_t dofs, ActArgs *a) {
    if (nargs != 8) {
        PyErr_SetString(PyExc_TypeError, "act(q, com, com_vel, foot_l, foot_r, contact_l, contact_r, p_torque)");
        return -1;
    }
    if ((a->contact[0] = PyObject_IsTrue(args[5])) < 0 || (a->contact[1] = PyObject_IsTrue(args[6])) < 0) return -1;
    if (get_doubles(args[0], dofs, &a->q, "q", 0, 1) < 0) return -1;
    if (get_doubles(args[1], 3, &a->com, "com", 0, 1) < 0) goto release_q;
    if (get_doubles(args[2], 3, &a->com_vel, "com_vel", 0, 1) < 0) goto release_com;
    if (get_doubles(args[3], 3, &a->foot_l, "foot_l", 0, 1) < 0) goto release_cv;
    if (get_doubles(args[4], 3, &a->foot_r, "foot_r", 0, 1) < 0) goto release_fl;
    if (get_doubles(args[7], dofs, &a->p_torque, "p_torque", 1, 1) < 0) goto release_fr;
    return 0;
release_fr:
    PyBuffer_Release(&a->foot_r);
release_fl:
    PyBuffer_Release(&a->foot_l);
release_cv:
    PyBuffer_Release(&a->com_vel);
release_com:
    PyBuffer_Release(&a->com);
release_q:
    PyBuffer_Release(&a->q);
    return -1;
}

static void release_act_args(ActArgs *a) {
    PyBuffer_Release(&a->p_torque);
    PyBuffer_Release(&a->foot_r);
    PyBuffer_Release(&a->foot_l);
    PyBuffer_Release(&a->com_vel);
    PyBuffer_Release(&a->com);
    PyBuffer_Release(&a->q);
}

#endif
