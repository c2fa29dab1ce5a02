/* Level counts of int8 gene codes per column: the base chromosome's histogram (base.py).
 *
 * At a population of 1,000 the pool holds 500 parents of 1,800 columns, and the
 * coordinator and every recipe worker count them once per generation. In numpy that
 * took about half of a worker's rebuild of a generation. Here each block of columns
 * has its counters in L1 while the rows stream past, with the GIL released. The counts
 * are integers: the same as any other way of counting them. */

#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <stdint.h>
#include <string.h>

#define BLOCK 32 /* columns per pass: 32 x 256 uint32 counters, 32 KB */

/* count_int8(codes, low, out): out[c, l] = how many rows r have codes[r, c] == low + l.
 *   codes: (rows, width) C-contiguous int8, every value in [low, low + levels);
 *   out: (columns, levels) C-contiguous writable int64, columns <= width, levels <= 256. */
static PyObject *count_int8(PyObject *module, PyObject *const *args, Py_ssize_t nargs) {
    if (nargs != 3) {
        PyErr_SetString(PyExc_TypeError, "count_int8(codes, low, out) takes 3 arguments");
        return NULL;
    }
    long low = PyLong_AsLong(args[1]);
    if (low == -1 && PyErr_Occurred()) return NULL;
    Py_buffer in, out;
    if (PyObject_GetBuffer(args[0], &in, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT) < 0) return NULL;
    if (PyObject_GetBuffer(args[2], &out, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT | PyBUF_WRITABLE) < 0) {
        PyBuffer_Release(&in);
        return NULL;
    }
    PyObject *result = NULL;
    if (in.ndim != 2 || in.itemsize != 1 || in.format == NULL || strcmp(in.format, "b") != 0) {
        PyErr_SetString(PyExc_ValueError, "codes: expected a (rows, width) C-contiguous int8 array");
        goto release;
    }
    int int64 = out.format != NULL && (strcmp(out.format, "l") == 0 || strcmp(out.format, "q") == 0);
    if (out.ndim != 2 || out.itemsize != 8 || !int64) {
        PyErr_SetString(PyExc_ValueError, "out: expected a (columns, levels) C-contiguous int64 array");
        goto release;
    }
    Py_ssize_t rows = in.shape[0], width = in.shape[1], n_cols = out.shape[0], k = out.shape[1];
    if (n_cols > width || k < 1 || k > 256) {
        PyErr_Format(PyExc_ValueError, "out: expected at most %zd columns and 1 to 256 levels, got (%zd, %zd)", width,
                     n_cols, k);
        goto release;
    }
    const int8_t *codes = in.buf;
    int64_t *counts = out.buf;
    uint8_t shift = (uint8_t)((-low) & 0xFF); /* level = value - low, modulo 256 */
    Py_BEGIN_ALLOW_THREADS;
    uint32_t block[BLOCK][256];
    for (Py_ssize_t c0 = 0; c0 < n_cols; c0 += BLOCK) {
        Py_ssize_t bw = n_cols - c0 < BLOCK ? n_cols - c0 : BLOCK;
        memset(block, 0, sizeof(block));
        for (Py_ssize_t r = 0; r < rows; r++) {
            const uint8_t *row = (const uint8_t *)(codes + r * width + c0);
            for (Py_ssize_t j = 0; j < bw; j++) block[j][(uint8_t)(row[j] + shift)]++;
        }
        for (Py_ssize_t j = 0; j < bw; j++) {
            int64_t *dst = counts + (c0 + j) * k;
            for (Py_ssize_t l = 0; l < k; l++) dst[l] = block[j][l];
        }
    }
    Py_END_ALLOW_THREADS;
    result = Py_NewRef(Py_None);
release:
    PyBuffer_Release(&out);
    PyBuffer_Release(&in);
    return result;
}

static PyMethodDef levels_methods[] = {
    {"count_int8", (PyCFunction)(void (*)(void))count_int8, METH_FASTCALL,
     "count_int8(codes, low, out): out[c, l] = the rows whose codes[:, c] equal low + l"},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef levels_module = {
    PyModuleDef_HEAD_INIT,
    .m_name = "_levels",
    .m_doc = "Level counts of int8 gene codes per column, compiled (npc_ga.ga.operators.base).",
    .m_size = -1,
    .m_methods = levels_methods,
};

PyMODINIT_FUNC PyInit__levels(void) { return PyModule_Create(&levels_module); }
