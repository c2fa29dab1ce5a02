/* Borrowing float64 arrays from Python in the controller's kernels: one check, one error text. */
#ifndef NPC_GA_BUFFERS_H
#define NPC_GA_BUFFERS_H

#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <string.h>

/* Borrow `o` as n contiguous float64 values (at least n if !exact), writable if asked;
 * `what` names it in the ValueError. Release the view with PyBuffer_Release. */
static int get_doubles(PyObject *o, Py_ssize_t n, Py_buffer *view, const char *what, int writable, int exact) {
    int flags = PyBUF_C_CONTIGUOUS | PyBUF_FORMAT | (writable ? PyBUF_WRITABLE : 0);
    if (PyObject_GetBuffer(o, view, flags) < 0) return -1;
    int size_ok = exact ? view->len == n * 8 : view->len >= n * 8;
    if (view->itemsize != 8 || view->format == NULL || strcmp(view->format, "d") != 0 || !size_ok) {
        PyErr_Format(PyExc_ValueError, "%s: expected %s%zd contiguous float64 values", what, exact ? "" : "at least ",
                     n);
        PyBuffer_Release(view);
        return -1;
    }
    return 0;
}

#endif
