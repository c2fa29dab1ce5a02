/* Borrowing numpy arrays in the GA's kernels (_hash.c, operators/_levels.c): one check, one
 * error text, and every view of a call released together whatever path it ends by. */
#ifndef NPC_GA_ARRAYS_H
#define NPC_GA_ARRAYS_H

#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <stdint.h>
#include <string.h>

/* The views of one call. */
typedef struct {
    Py_buffer b[7]; /* the most one call takes */
    int n;
} Buffers;

static void release_all(Buffers *bufs) {
    for (int i = 0; i < bufs->n; i++) PyBuffer_Release(&bufs->b[i]);
}

/* Borrow `arg` as a C-contiguous array of `ndim` dimensions, items of `itemsize` bytes and a
 * format one of the letters `formats`, writable if asked; `what` names it in the ValueError. */
static Py_buffer *get(Buffers *bufs, PyObject *arg, int writable, int ndim, Py_ssize_t itemsize, const char *formats,
                      const char *what) {
    Py_buffer *view = &bufs->b[bufs->n];
    int flags = PyBUF_C_CONTIGUOUS | PyBUF_FORMAT | (writable ? PyBUF_WRITABLE : 0);
    if (PyObject_GetBuffer(arg, view, flags) < 0) return NULL;
    bufs->n++;
    if (view->ndim != ndim || view->itemsize != itemsize || view->format == NULL || strlen(view->format) != 1 ||
        strchr(formats, view->format[0]) == NULL) {
        PyErr_Format(PyExc_ValueError, "%s: expected a C-contiguous array of %d dimension(s), format '%s' and %zd-byte items",
                     what, ndim, formats, itemsize);
        return NULL;
    }
    return view;
}

/* Borrow the runs a kernel reads, args[0..2]: the items (n,), of `itemsize` bytes and a format
 * one of `formats`, named `what`; and starts and lengths (p,) int64 of one size. */
static int get_runs(Buffers *bufs, PyObject *const *args, Py_ssize_t itemsize, const char *formats, const char *what,
                    Py_buffer **in, Py_buffer **starts, Py_buffer **lengths) {
    *in = get(bufs, args[0], 0, 1, itemsize, formats, what);
    *starts = *in ? get(bufs, args[1], 0, 1, 8, "lq", "starts") : NULL;
    *lengths = *starts ? get(bufs, args[2], 0, 1, 8, "lq", "lengths") : NULL;
    if (*lengths == NULL) return 0;
    if ((*lengths)->shape[0] != (*starts)->shape[0]) {
        PyErr_SetString(PyExc_ValueError, "starts, lengths: expected one size");
        return 0;
    }
    return 1;
}

/* Check that every run [starts[r], starts[r] + lengths[r]) of `p` lies within the first `n` items
 * and is at most `longest` long; else raise IndexError naming the first that does not, its items
 * `unit`, all of them `whole`, and the longest `limit_before` longest `limit_after`. */
static int runs_within(const int64_t *start, const int64_t *length, Py_ssize_t p, Py_ssize_t n, Py_ssize_t longest,
                       const char *unit, const char *whole, const char *limit_before, const char *limit_after) {
    for (Py_ssize_t r = 0; r < p; r++)
        if (start[r] < 0 || length[r] < 0 || length[r] > longest || start[r] > n - length[r]) {
            PyErr_Format(PyExc_IndexError,
                         "genome %zd: %s [%lld, %lld + %lld) are not within the %zd %s, or longer than %s%zd%s", r,
                         unit, (long long)start[r], (long long)start[r], (long long)length[r], n, whole, limit_before,
                         longest, limit_after);
            return 0;
        }
    return 1;
}

#endif
