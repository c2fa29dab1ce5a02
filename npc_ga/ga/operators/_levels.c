/* The base chromosome's modes of int8 gene codes (base.py) and the diversity's moments (stats.py).
 *
 * At a population of 1,000 the pool holds 500 parents of 1,800 values, and the
 * coordinator and every recipe worker find their modes once per generation. In numpy
 * that took about half of a worker's rebuild of a generation. Here each block of
 * positions has its counters in L1 while the parents stream past, with the GIL released.
 * The counts and sums are integers: the same as any other way of counting them. */

#include "../_arrays.h"

#define BLOCK 32 /* positions per pass: 32 x 256 uint32 counters, 32 KB */

/* mode_int8(codes, starts, lengths, low, mode, ties, tied, tied_start) -> how many tied levels were written.
 *
 * The level counts of some genomes' codes per position, each genome aligned from its first
 * value (a position counts the genomes that have it), reduced at once to what pick_mode
 * (base.py) reads of them: per position, the first level of the largest count, how many
 * levels share that count, and those levels in ascending order. The counts of a block of
 * positions never leave L1, and no (positions, levels) table is written.
 *   codes: (n,) int8, the genomes one after another, every value in [low, low + levels);
 *   starts, lengths: (p,) int64: genome r is codes[starts[r] : starts[r] + lengths[r]];
 *   mode, ties, tied_start: (positions,) int64 out, positions >= every length;
 *   tied: (positions * levels,) int16 out, levels = its length / positions, 1 to 256. Position
 *     c's tied levels are tied[tied_start[c] : tied_start[c] + ties[c]] where ties[c] > 1. */
static PyObject *mode_int8(PyObject *module, PyObject *const *args, Py_ssize_t nargs) {
    if (nargs != 8) {
        PyErr_SetString(PyExc_TypeError,
                        "mode_int8(codes, starts, lengths, low, mode, ties, tied, tied_start) takes 8 arguments");
        return NULL;
    }
    long low = PyLong_AsLong(args[3]);
    if (low == -1 && PyErr_Occurred()) return NULL;
    Buffers bufs = {.n = 0};
    PyObject *result = NULL;
    Py_buffer *in, *starts, *lengths;
    int runs = get_runs(&bufs, args, 1, "b", "codes", &in, &starts, &lengths);
    Py_buffer *mode = runs ? get(&bufs, args[4], 1, 1, 8, "lq", "mode") : NULL;
    Py_buffer *ties = mode ? get(&bufs, args[5], 1, 1, 8, "lq", "ties") : NULL;
    Py_buffer *tied = ties ? get(&bufs, args[6], 1, 1, 2, "h", "tied") : NULL;
    Py_buffer *tied_start = tied ? get(&bufs, args[7], 1, 1, 8, "lq", "tied_start") : NULL;
    if (tied_start == NULL) goto release;
    Py_ssize_t n = in->shape[0], p = starts->shape[0], n_cols = mode->shape[0];
    if (n_cols < 1 || ties->shape[0] != n_cols || tied_start->shape[0] != n_cols || tied->shape[0] % n_cols != 0 ||
        tied->shape[0] < n_cols || tied->shape[0] / n_cols > 256) {
        PyErr_SetString(PyExc_ValueError,
                        "mode, ties, tied_start: expected one size of at least 1, and tied 1 to 256 levels per position");
        goto release;
    }
    Py_ssize_t k = tied->shape[0] / n_cols;
    const int64_t *start = starts->buf, *length = lengths->buf;
    if (!runs_within(start, length, p, n, n_cols, "values", "codes", "", "")) goto release;
    const int8_t *codes = in->buf;
    int64_t *mode_out = mode->buf, *ties_out = ties->buf, *start_out = tied_start->buf;
    int16_t *tied_out = tied->buf;
    Py_ssize_t written = 0;
    uint8_t shift = (uint8_t)((-low) & 0xFF); /* level = value - low, modulo 256 */
    Py_BEGIN_ALLOW_THREADS;
    uint32_t block[BLOCK][256];
    for (Py_ssize_t c0 = 0; c0 < n_cols; c0 += BLOCK) {
        Py_ssize_t bw = n_cols - c0 < BLOCK ? n_cols - c0 : BLOCK;
        memset(block, 0, sizeof(block));
        for (Py_ssize_t r = 0; r < p; r++) {
            Py_ssize_t m = length[r] - c0 < bw ? length[r] - c0 : bw;
            const uint8_t *row = (const uint8_t *)(codes + start[r] + c0);
            for (Py_ssize_t j = 0; j < m; j++) block[j][(uint8_t)(row[j] + shift)]++;
        }
        for (Py_ssize_t j = 0; j < bw; j++) {
            const uint32_t *count = block[j];
            uint32_t top = count[0];
            Py_ssize_t first = 0, n_top = 1;
            for (Py_ssize_t l = 1; l < k; l++) {
                if (count[l] > top) {
                    top = count[l];
                    first = l;
                    n_top = 1;
                } else if (count[l] == top) {
                    n_top++;
                }
            }
            Py_ssize_t c = c0 + j;
            mode_out[c] = first;
            ties_out[c] = n_top;
            start_out[c] = written;
            if (n_top > 1)
                for (Py_ssize_t l = first; l < k; l++)
                    if (count[l] == top) tied_out[written++] = (int16_t)l;
        }
    }
    Py_END_ALLOW_THREADS;
    result = PyLong_FromSsize_t(written);
release:
    release_all(&bufs);
    return result;
}

/* moments_int8(codes, starts, lengths, s1, s2): per position, the exact sum and sum of squares
 * of the codes of some genomes, each aligned from its first value (the population
 * diversity's moments, stats.py).
 *   codes: (n,) int8, the genomes one after another;
 *   starts, lengths: (p,) int64: genome r is codes[starts[r] : starts[r] + lengths[r]];
 *   s1, s2: (width,) int64 out, width >= every length. */
static PyObject *moments_int8(PyObject *module, PyObject *const *args, Py_ssize_t nargs) {
    if (nargs != 5) {
        PyErr_SetString(PyExc_TypeError, "moments_int8(codes, starts, lengths, s1, s2) takes 5 arguments");
        return NULL;
    }
    Buffers bufs = {.n = 0};
    PyObject *result = NULL;
    Py_buffer *in, *starts, *lengths;
    int runs = get_runs(&bufs, args, 1, "b", "codes", &in, &starts, &lengths);
    Py_buffer *s1 = runs ? get(&bufs, args[3], 1, 1, 8, "lq", "s1") : NULL;
    Py_buffer *s2 = s1 ? get(&bufs, args[4], 1, 1, 8, "lq", "s2") : NULL;
    if (s2 == NULL) goto release;
    Py_ssize_t n = in->shape[0], p = starts->shape[0], width = s1->shape[0];
    if (s2->shape[0] != width) {
        PyErr_SetString(PyExc_ValueError, "s1, s2: expected one size");
        goto release;
    }
    const int64_t *start = starts->buf, *length = lengths->buf;
    if (!runs_within(start, length, p, n, width, "values", "codes", "", "")) goto release;
    const int8_t *codes = in->buf;
    int64_t *sum = s1->buf, *squares = s2->buf;
    Py_BEGIN_ALLOW_THREADS;
    /* 32-bit partial sums: a block of genomes cannot overflow them (2^16 of 128^2) */
    enum { ROWS = 1 << 16, COLS = 1024 };
    int32_t a[COLS];
    uint32_t b[COLS];
    for (Py_ssize_t c0 = 0; c0 < width; c0 += COLS) {
        Py_ssize_t bw = width - c0 < COLS ? width - c0 : COLS;
        for (Py_ssize_t j = 0; j < bw; j++) sum[c0 + j] = squares[c0 + j] = 0;
        for (Py_ssize_t r0 = 0; r0 < p; r0 += ROWS) {
            Py_ssize_t r1 = p - r0 < ROWS ? p : r0 + ROWS;
            memset(a, 0, sizeof(a));
            memset(b, 0, sizeof(b));
            for (Py_ssize_t r = r0; r < r1; r++) {
                Py_ssize_t m = length[r] - c0 < bw ? length[r] - c0 : bw;
                const int8_t *row = codes + start[r] + c0;
                for (Py_ssize_t j = 0; j < m; j++) {
                    int32_t v = row[j];
                    a[j] += v;
                    b[j] += (uint32_t)(v * v);
                }
            }
            for (Py_ssize_t j = 0; j < bw; j++) {
                sum[c0 + j] += a[j];
                squares[c0 + j] += b[j];
            }
        }
    }
    Py_END_ALLOW_THREADS;
    result = Py_NewRef(Py_None);
release:
    release_all(&bufs);
    return result;
}

static PyMethodDef levels_methods[] = {
    {"mode_int8", (PyCFunction)(void (*)(void))mode_int8, METH_FASTCALL,
     "mode_int8(codes, starts, lengths, low, mode, ties, tied, tied_start): the genomes' modes per position"},
    {"moments_int8", (PyCFunction)(void (*)(void))moments_int8, METH_FASTCALL,
     "moments_int8(codes, starts, lengths, s1, s2): per position, the sums and sums of squares of the genomes"},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef levels_module = {
    PyModuleDef_HEAD_INIT,
    .m_name = "_levels",
    .m_doc = "Modes and moments of int8 gene codes per position, compiled (npc_ga.ga).",
    .m_size = -1,
    .m_methods = levels_methods,
};

PyMODINIT_FUNC PyInit__levels(void) { return PyModule_Create(&levels_module); }
