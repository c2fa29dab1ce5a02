/* The weighted word sums of the genome hash (genome_hash.py), compiled.
 *
 * A genome's hash starts from the sum of its 32-bit words, each times the odd
 * 64-bit key of its position, modulo 2^64. The coordinator hashes every genome of
 * a generation, and every recipe worker and recipe-bag reader every genome it
 * rebuilds. numpy widened every word to 64 bits first, and a population of
 * genomes of different lengths took a sum per gene and then per genome. Here each
 * genome is one pass over its words, with four sums in flight. Integer sums that
 * wrap modulo 2^64: the same whatever the order or the flags. */

#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <stdint.h>
#include <string.h>

/* Get `arg` as a C-contiguous 1-D buffer of `itemsize`-byte items of one of the formats
 * `formats`, writable if asked; name it `what` in the error. */
static int get(PyObject *arg, Py_buffer *view, int writable, Py_ssize_t itemsize, const char *formats,
               const char *what) {
    int flags = PyBUF_C_CONTIGUOUS | PyBUF_FORMAT | (writable ? PyBUF_WRITABLE : 0);
    if (PyObject_GetBuffer(arg, view, flags) < 0) return 0;
    if (view->ndim != 1 || view->itemsize != itemsize || view->format == NULL || strlen(view->format) != 1 ||
        strchr(formats, view->format[0]) == NULL) {
        PyErr_Format(PyExc_ValueError, "%s: expected a C-contiguous 1-D array of format '%s' and %zd-byte items",
                     what, formats, itemsize);
        PyBuffer_Release(view);
        return 0;
    }
    return 1;
}

/* weighted_sums(words, starts, lengths, keys, out): out[r] = sum over j < lengths[r] of
 * words[starts[r] + j] * keys[j], modulo 2^64.
 *   words: (n,) uint32; starts, lengths: (p,) int64, each run within the n words and at
 *   most as long as keys; keys: (m,) uint64; out: (p,) uint64. */
static PyObject *weighted_sums(PyObject *module, PyObject *const *args, Py_ssize_t nargs) {
    if (nargs != 5) {
        PyErr_SetString(PyExc_TypeError, "weighted_sums(words, starts, lengths, keys, out) takes 5 arguments");
        return NULL;
    }
    Py_buffer b[5];
    static const struct {
        int writable;
        Py_ssize_t itemsize;
        const char *formats, *what;
    } spec[5] = {{0, 4, "IL", "words"}, {0, 8, "lq", "starts"}, {0, 8, "lq", "lengths"}, {0, 8, "LQ", "keys"},
                 {1, 8, "LQ", "out"}};
    int got = 0;
    PyObject *result = NULL;
    for (; got < 5; got++)
        if (!get(args[got], &b[got], spec[got].writable, spec[got].itemsize, spec[got].formats, spec[got].what))
            goto release;
    Py_ssize_t n = b[0].shape[0], p = b[1].shape[0], m = b[3].shape[0];
    if (b[2].shape[0] != p || b[4].shape[0] != p) {
        PyErr_SetString(PyExc_ValueError, "starts, lengths, out: expected one size");
        goto release;
    }
    const uint32_t *words = b[0].buf;
    const int64_t *start = b[1].buf, *length = b[2].buf;
    const uint64_t *keys = b[3].buf;
    uint64_t *out = b[4].buf;
    for (Py_ssize_t r = 0; r < p; r++)
        if (start[r] < 0 || length[r] < 0 || length[r] > m || start[r] > n - length[r]) {
            PyErr_Format(PyExc_IndexError,
                         "genome %zd: words [%lld, %lld + %lld) are not within the %zd words, or longer than the %zd "
                         "keys",
                         r, (long long)start[r], (long long)start[r], (long long)length[r], n, m);
            goto release;
        }
    Py_BEGIN_ALLOW_THREADS;
    for (Py_ssize_t r = 0; r < p; r++) {
        const uint32_t *w = words + start[r];
        Py_ssize_t len = length[r], j = 0;
        uint64_t s0 = 0, s1 = 0, s2 = 0, s3 = 0;
        for (; j + 4 <= len; j += 4) {
            s0 += (uint64_t)w[j] * keys[j];
            s1 += (uint64_t)w[j + 1] * keys[j + 1];
            s2 += (uint64_t)w[j + 2] * keys[j + 2];
            s3 += (uint64_t)w[j + 3] * keys[j + 3];
        }
        for (; j < len; j++) s0 += (uint64_t)w[j] * keys[j];
        out[r] = s0 + s1 + s2 + s3;
    }
    Py_END_ALLOW_THREADS;
    result = Py_NewRef(Py_None);
release:
    for (int i = 0; i < got; i++) PyBuffer_Release(&b[i]);
    return result;
}

static PyMethodDef hash_methods[] = {
    {"weighted_sums", (PyCFunction)(void (*)(void))weighted_sums, METH_FASTCALL,
     "weighted_sums(words, starts, lengths, keys, out): each run's words times their positions' keys, summed"},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef hash_module = {
    PyModuleDef_HEAD_INIT,
    .m_name = "_hash",
    .m_doc = "The genome hash's weighted word sums, compiled (npc_ga.ga.genome_hash).",
    .m_size = -1,
    .m_methods = hash_methods,
};

PyMODINIT_FUNC PyInit__hash(void) { return PyModule_Create(&hash_module); }
