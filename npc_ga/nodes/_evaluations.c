/* An EvaluationBatch's records read from its CDR into columns (cdr.evaluation_columns).
 *
 * The coordinator takes every answer of a run. Read in Python, a record cost a few
 * microseconds: three length reads to find its layout, an unpack, and an object of
 * its fields. Here a batch is one pass: each record's numbers go to a fixed row, and
 * its three strings to a small table of the distinct (run id, worker, end reason)
 * triples, which a batch repeats. The layout is CDR's, as cdr._evaluation_layout
 * writes it; test/nodes/test_cdr.py reads the same bytes both ways. */

#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <stdint.h>
#include <math.h>
#include <string.h>

#define MAX_TEXTS 64 /* distinct triples per batch; more and the Python reader takes it */
#define EVAL_MIN (3 * 5 + 4 * 4 + 4 * 8) /* three empty strings (length and NUL) and the numbers */

typedef struct { /* one record's numbers: the dtype cdr.ROW reads */
    double fitness, distance, sim_time, wall_time;
    uint32_t generation, individual, attempt, steps, genes_appended, text;
    uint32_t facts; /* FACT_* bits: what the coordinator's checks ask of the numbers */
    uint32_t pad;
} row_t;

/* Facts of a record's numbers (cdr.FACTS names them): which checks refuse a record is the
 * coordinator's rule (messages.refused_evaluations), not this reader's. */
#define FACT_FITNESS_INF 1u
#define FACT_FITNESS_NEGATIVE 2u /* below 0, not NaN */
#define FACT_DISTANCE_INF 4u
#define FACT_DISTANCE_NEGATIVE 8u
#define FACT_TIME_BAD 16u /* sim_time or wall_time not finite, or below 0 */

static void note(row_t *row) {
    row->facts = (isinf(row->fitness) ? FACT_FITNESS_INF : 0) | (row->fitness < 0 ? FACT_FITNESS_NEGATIVE : 0) |
                 (isinf(row->distance) ? FACT_DISTANCE_INF : 0) | (row->distance < 0 ? FACT_DISTANCE_NEGATIVE : 0) |
                 (isfinite(row->sim_time) && row->sim_time >= 0 && isfinite(row->wall_time) && row->wall_time >= 0
                      ? 0
                      : FACT_TIME_BAD);
    row->pad = 0;
}

/* note_facts(rows): set the facts of each row_t of the writable buffer `rows` (rows read otherwise). */
static PyObject *note_facts(PyObject *module, PyObject *arg) {
    Py_buffer buf;
    if (PyObject_GetBuffer(arg, &buf, PyBUF_WRITABLE) < 0) return NULL;
    if (buf.len % (Py_ssize_t)sizeof(row_t) != 0) {
        PyBuffer_Release(&buf);
        PyErr_SetString(PyExc_ValueError, "rows: expected a whole number of cdr.ROW rows");
        return NULL;
    }
    for (row_t *row = buf.buf, *end = row + buf.len / (Py_ssize_t)sizeof(row_t); row < end; row++) note(row);
    PyBuffer_Release(&buf);
    Py_RETURN_NONE;
}

typedef struct {
    const char *s[3];
    uint32_t n[3]; /* bytes, with the NUL */
} texts_t;

typedef struct {
    const char *data;
    Py_ssize_t size, pos; /* pos counts from the start of the data, header included */
} reader_t;

/* Align to `size` from the end of the 4-byte header; 0 if what follows has fewer than `need` bytes. */
static int take(reader_t *r, Py_ssize_t align, Py_ssize_t need) {
    r->pos += (align - (r->pos - 4) % align) % align;
    return r->pos <= r->size && r->size - r->pos >= need;
}

static uint32_t u32(reader_t *r) {
    uint32_t v;
    memcpy(&v, r->data + r->pos, 4);
    r->pos += 4;
    return v;
}

static double f64(reader_t *r) {
    double v;
    memcpy(&v, r->data + r->pos, 8);
    r->pos += 8;
    return v;
}

/* A string: its length with the NUL, then its bytes; 0 (and an error set) if it is not one. */
static int string(reader_t *r, Py_ssize_t k, const char **s, uint32_t *n) {
    if (!take(r, 4, 4)) goto short_of;
    *n = u32(r);
    if (*n == 0) {
        PyErr_Format(PyExc_ValueError, "evaluations[%zd]: a string of 0 bytes (each ends in its NUL)", k);
        return 0;
    }
    if ((Py_ssize_t)*n > r->size - r->pos) goto short_of;
    *s = r->data + r->pos;
    if ((*s)[*n - 1] != '\0') {
        PyErr_Format(PyExc_ValueError, "evaluations[%zd]: a string that does not end in NUL", k);
        return 0;
    }
    r->pos += *n;
    return 1;
short_of:
    PyErr_Format(PyExc_ValueError, "evaluations[%zd] does not fit in the %zd bytes of the message", k, r->size);
    return 0;
}

static int same(const texts_t *a, const texts_t *b) {
    for (int i = 0; i < 3; i++)
        if (a->n[i] != b->n[i] || memcmp(a->s[i], b->s[i], a->n[i]) != 0) return 0;
    return 1;
}

/* read_evaluations(data) -> (rows, texts, end), or None for a batch of more than MAX_TEXTS
 * distinct triples.
 *   rows: bytes of one row_t per record; texts: [(run id, worker, end reason)] as bytes
 *   without their NULs, which row.text indexes; end: where the episodes sequence starts
 *   to be read (before its alignment). */
static PyObject *read_evaluations(PyObject *module, PyObject *arg) {
    Py_buffer in;
    if (PyObject_GetBuffer(arg, &in, PyBUF_SIMPLE) < 0) return NULL;
    PyObject *rows = NULL, *texts = NULL, *result = NULL;
    reader_t r = {in.buf, in.len, 4};
    const unsigned char *head = in.buf;
    if (in.len < 8 || head[0] != 0 || head[1] != 1) {
        PyErr_SetString(PyExc_ValueError, "not little-endian CDR");
        goto done;
    }
    uint32_t count = u32(&r);
    if ((Py_ssize_t)count * EVAL_MIN > r.size - r.pos) {
        PyErr_Format(PyExc_ValueError, "evaluations: %u cannot fit in %zd bytes", count, r.size);
        goto done;
    }
    rows = PyBytes_FromStringAndSize(NULL, (Py_ssize_t)count * (Py_ssize_t)sizeof(row_t));
    if (rows == NULL) goto done;
    row_t *row = (row_t *)PyBytes_AS_STRING(rows);
    texts_t seen[MAX_TEXTS];
    int distinct = 0, last = -1;
    for (Py_ssize_t k = 0; k < count; k++, row++) {
        texts_t t;
        if (!string(&r, k, &t.s[0], &t.n[0])) goto done;
        if (!take(&r, 4, 8)) goto short_of;
        row->generation = u32(&r);
        row->individual = u32(&r);
        if (!string(&r, k, &t.s[1], &t.n[1])) goto done;
        if (!take(&r, 4, 4)) goto short_of;
        row->attempt = u32(&r);
        if (!take(&r, 8, 24)) goto short_of;
        row->fitness = f64(&r);
        row->distance = f64(&r);
        row->steps = u32(&r);
        row->genes_appended = u32(&r);
        if (!string(&r, k, &t.s[2], &t.n[2])) goto done;
        if (!take(&r, 8, 16)) goto short_of;
        row->sim_time = f64(&r);
        row->wall_time = f64(&r);
        note(row);
        int found = (last >= 0 && same(&seen[last], &t)) ? last : -1;
        for (int i = 0; found < 0 && i < distinct; i++)
            if (same(&seen[i], &t)) found = i;
        if (found < 0) {
            if (distinct == MAX_TEXTS) {
                Py_INCREF(Py_None);
                result = Py_None;
                goto done;
            }
            seen[distinct] = t;
            found = distinct++;
        }
        row->text = (uint32_t)(last = found);
        continue;
    short_of:
        PyErr_Format(PyExc_ValueError, "evaluations[%zd] does not fit in the %zd bytes of the message", k, r.size);
        goto done;
    }
    texts = PyList_New(distinct);
    if (texts == NULL) goto done;
    for (int i = 0; i < distinct; i++) {
        PyObject *t = Py_BuildValue("(y#y#y#)", seen[i].s[0], (Py_ssize_t)seen[i].n[0] - 1, seen[i].s[1],
                                    (Py_ssize_t)seen[i].n[1] - 1, seen[i].s[2], (Py_ssize_t)seen[i].n[2] - 1);
        if (t == NULL) goto done;
        PyList_SET_ITEM(texts, i, t);
    }
    result = Py_BuildValue("(OOn)", rows, texts, r.pos);
done:
    Py_XDECREF(rows);
    Py_XDECREF(texts);
    PyBuffer_Release(&in);
    return result;
}

static PyMethodDef methods[] = {
    {"read_evaluations", read_evaluations, METH_O, "An EvaluationBatch's records as (rows, texts, end)."},
    {"note_facts", note_facts, METH_O, "Set the facts of rows read otherwise."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_evaluations", NULL, -1, methods};

PyMODINIT_FUNC PyInit__evaluations(void) { return PyModule_Create(&module); }
