/* The weighted word sums of the genome hash (genome_hash.py), compiled.
 *
 * A genome's hash starts from the sum of its 32-bit words, each times the odd
 * 64-bit key of its position, modulo 2^64. The coordinator hashes every genome of
 * a generation, and every recipe worker and recipe-bag reader every genome it
 * rebuilds. numpy widened every word to 64 bits first, and a population of
 * genomes of different lengths took a sum per gene and then per genome. Here each
 * genome is one pass over its words, with four sums in flight. Integer sums that
 * wrap modulo 2^64: the same whatever the order or the flags. */

#include "_arrays.h"

/* weighted_sums(words, starts, lengths, keys, out): out[r] = sum over j < lengths[r] of
 * words[starts[r] + j] * keys[j], modulo 2^64.
 *   words: (n,) uint32; starts, lengths: (p,) int64, each run within the n words and at
 *   most as long as keys; keys: (m,) uint64; out: (p,) uint64. */
static PyObject *weighted_sums(PyObject *module, PyObject *const *args, Py_ssize_t nargs) {
    if (nargs != 5) {
        PyErr_SetString(PyExc_TypeError, "weighted_sums(words, starts, lengths, keys, out) takes 5 arguments");
        return NULL;
    }
    Buffers bufs = {.n = 0};
    PyObject *result = NULL;
    Py_buffer *in, *starts, *lengths;
    int runs = get_runs(&bufs, args, 4, "IL", "words", &in, &starts, &lengths);
    Py_buffer *key = runs ? get(&bufs, args[3], 0, 1, 8, "LQ", "keys") : NULL;
    Py_buffer *sums = key ? get(&bufs, args[4], 1, 1, 8, "LQ", "out") : NULL;
    if (sums == NULL) goto release;
    Py_ssize_t n = in->shape[0], p = starts->shape[0], m = key->shape[0];
    if (sums->shape[0] != p) {
        PyErr_SetString(PyExc_ValueError, "starts, out: expected one size");
        goto release;
    }
    const uint32_t *words = in->buf;
    const int64_t *start = starts->buf, *length = lengths->buf;
    const uint64_t *keys = key->buf;
    uint64_t *out = sums->buf;
    if (!runs_within(start, length, p, n, m, "words", "words", "the ", " keys")) goto release;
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
    release_all(&bufs);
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
