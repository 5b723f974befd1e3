/* irb6_plan._csv17: the CSV's rows with every float as CPython's '%.17g' % x, byte for byte.
 *
 * A float's 17 significant digits are the nearest integer to |x| * 10^(16 - X), X the decimal
 * exponent of its leading digit. That product is taken in the C `long double` (at least 64 bits
 * of mantissa, one rounding for 10^0..10^27, two beyond): its error is below 0.011 of a unit of
 * the 17th digit, so where the product's fraction is not within 1/64 of a half the nearest
 * integer is the exact rounding's. Every other value (near a tie, outside 1e-36..1e43, zero, inf,
 * NaN, or where `long double` is no wider than `double`) is formatted by CPython's own
 * PyOS_double_to_string(x, 'g', 17, 0), which is what '%.17g' % x calls. The layout is then
 * C's %g: fixed notation for -4 <= X < 17, else d.ddde+XX, trailing zeros removed.
 * tests/test_native.py compares the two on millions of values, ties and boundaries included.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include <float.h>
#include <math.h>
#include <stdint.h>
#include <string.h>

#define CELL_MAX 48 /* the room a cell is formatted into: "-1.2345678901234567e-308" is 24 characters, and
                     * the digits, copied 16 or 17 at a time, may be written up to 35 bytes in */

#if LDBL_MANT_DIG >= 64
#define FAST_PATH 1
static const char PAIRS[] = "00010203040506070809101112131415161718192021222324252627282930313233343536373839"
                            "40414243444546474849505152535455565758596061626364656667686970717273747576777879"
                            "8081828384858687888990919293949596979899";
static const long double P10[28] = {
    1e0L,  1e1L,  1e2L,  1e3L,  1e4L,  1e5L,  1e6L,  1e7L,  1e8L,  1e9L,  1e10L, 1e11L, 1e12L, 1e13L,
    1e14L, 1e15L, 1e16L, 1e17L, 1e18L, 1e19L, 1e20L, 1e21L, 1e22L, 1e23L, 1e24L, 1e25L, 1e26L, 1e27L,
};
/* 10^n as the nearest double, n in P10D_MIN..P10D_MAX: a first guess of a value's decimal exponent
 * (exact for 0 <= n <= 22; the guess is checked against the exact product, so the others may be off). */
#define P10D_MIN (-10)
#define P10D_MAX 43
static const double P10D[P10D_MAX - P10D_MIN + 1] = {
    1e-10, 1e-9, 1e-8, 1e-7, 1e-6, 1e-5, 1e-4, 1e-3, 1e-2, 1e-1, 1e0,  1e1,  1e2,  1e3,  1e4,  1e5,  1e6,  1e7,
    1e8,   1e9,  1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16, 1e17, 1e18, 1e19, 1e20, 1e21, 1e22, 1e23, 1e24, 1e25,
    1e26,  1e27, 1e28, 1e29, 1e30, 1e31, 1e32, 1e33, 1e34, 1e35, 1e36, 1e37, 1e38, 1e39, 1e40, 1e41, 1e42, 1e43,
};
#else
#define FAST_PATH 0
#endif

/* CPython's '%.17g' % x into out; the number of characters, or -1 with an exception set. */
static int g17_cpython(double x, char *out)
{
    char *s = PyOS_double_to_string(x, 'g', 17, 0, NULL);
    if (s == NULL) {
        return -1;
    }
    size_t n = strlen(s);
    if (n >= CELL_MAX) {
        PyMem_Free(s);
        PyErr_SetString(PyExc_SystemError, "_csv17: a formatted float is longer than expected");
        return -1;
    }
    memcpy(out, s, n);
    PyMem_Free(s);
    return (int)n;
}

#if FAST_PATH
/* |x| * 10^(16 - e): s = 16 - e in -26..52. */
static long double scaled(double ax, int e)
{
    int s = 16 - e;
    if (s < 0) {
        return (long double)ax / P10[-s];
    }
    if (s <= 27) {
        return (long double)ax * P10[s];
    }
    return ((long double)ax * P10[27]) * P10[s - 27];
}
#endif

#define E16 UINT64_C(10000000000000000)
#define E17 UINT64_C(100000000000000000)

#if FAST_PATH && defined(__SIZEOF_INT128__)
#define EXACT_PATH 1
typedef unsigned __int128 u128;
static const uint64_t P5[28] = {
    UINT64_C(1), UINT64_C(5), UINT64_C(25), UINT64_C(125), UINT64_C(625), UINT64_C(3125), UINT64_C(15625),
    UINT64_C(78125), UINT64_C(390625), UINT64_C(1953125), UINT64_C(9765625), UINT64_C(48828125),
    UINT64_C(244140625), UINT64_C(1220703125), UINT64_C(6103515625), UINT64_C(30517578125),
    UINT64_C(152587890625), UINT64_C(762939453125), UINT64_C(3814697265625), UINT64_C(19073486328125),
    UINT64_C(95367431640625), UINT64_C(476837158203125), UINT64_C(2384185791015625),
    UINT64_C(11920928955078125), UINT64_C(59604644775390625), UINT64_C(298023223876953125),
    UINT64_C(1490116119384765625), UINT64_C(7450580596923828125),
};

/* m * 2^k * 10^s for 0 <= s <= 27, exactly: its floor in *fl (UINT64_MAX if >= 2^63), and the
 * nearest integer, ties to even, returned. */
static inline uint64_t exact_scaled(uint64_t m, int k, int s, uint64_t *fl)
{
    u128 prod = (u128)m * P5[s]; /* < 2^53 * 5^27 < 2^117 */
    int sh = k + s;
    if (sh >= 0) {
        if (sh >= 64 || (prod >> (63 - sh)) != 0) {
            *fl = UINT64_MAX;
            return UINT64_MAX;
        }
        *fl = (uint64_t)(prod << sh);
        return *fl;
    }
    sh = -sh;
    if (sh >= 127) {
        *fl = 0;
        return 0;
    }
    u128 q = prod >> sh, rem = prod - (q << sh), half = (u128)1 << (sh - 1);
    if ((q >> 63) != 0) {
        *fl = UINT64_MAX;
        return UINT64_MAX;
    }
    *fl = (uint64_t)q;
    return (uint64_t)q + (uint64_t)((rem > half) | ((rem == half) & (unsigned)(q & 1u))); /* no branch */
}
/* digits17 for 1e-10 <= ax < 1e16 (bits: its IEEE bits; ax in [2^(k2-1), 2^k2); ex: its decimal
 * exponent or one less): ax * 10^(16 - ex) exactly in integers, rounded half to even. */
static inline int exact_digits(uint64_t bits, int k2, int ex, int *e, uint64_t *d)
{
    const int s = 16 - ex;
    const uint64_t m = (bits & ((UINT64_C(1) << 52) - 1)) | (UINT64_C(1) << 52); /* ax = m * 2^k */
    const int k = k2 - 53;
    uint64_t fl, r = exact_scaled(m, k, s, &fl);
    if (fl >= E17) {
        ex += 1;
        r = exact_scaled(m, k, s - 1, &fl);
    }
    else if (fl < E16) {
        ex -= 1;
        r = exact_scaled(m, k, s + 1, &fl);
    }
    if (fl < E16 || fl >= E17) {
        return -1;
    }
    *e = ex;
    *d = r;
    return 0;
}
#else
#define EXACT_PATH 0
#endif

/* The 17 significant digits of ax > 0 as an integer *d in [10^16, 10^17] (10^17: rounded up to
 * the next power of ten) and the decimal exponent *e of its leading digit; -1 where CPython
 * must format it instead. */
static inline int digits17(double ax, int *e, uint64_t *d)
{
#if FAST_PATH
    if (!(ax >= 1e-36 && ax < 1e43)) { /* zero, tiny, huge, inf, NaN */
        return -1;
    }
    uint64_t bits;
    memcpy(&bits, &ax, sizeof bits);
    const int be = (int)(bits >> 52); /* a normal number here (ax >= 1e-36): the biased exponent, sign 0 */
    const int k2 = be - 1022;         /* ax in [2^(k2-1), 2^k2), as frexp has it */
    /* floor((k2 - 1) * log10(2)), exact for |k2| < 1600 (78913 / 2^18 = log10(2) to 6e-7) */
    int ex = (int)(((int64_t)(k2 - 1) * 78913) >> 18);
    if (ex + 1 >= P10D_MIN && ex + 1 <= P10D_MAX) {
        ex += ax >= P10D[ex + 1 - P10D_MIN]; /* ex or ex + 1 (no branch: either is as likely); a
                                                misjudged boundary is caught below */
    }
#if EXACT_PATH
    if (16 - ex >= 1 && 16 - ex <= 26) { /* ax * 10^s in integers: 1e-10 <= ax < 1e16 */
        return exact_digits(bits, k2, ex, e, d);
    }
#endif
    long double y = scaled(ax, ex);
    if (y >= 1e17L) {
        ex += 1;
        y = scaled(ax, ex);
    }
    else if (y < 1e16L) {
        ex -= 1;
        y = scaled(ax, ex);
    }
    long double fl = floorl(y);
    long double f = y - fl;
    if (fabsl(f - 0.5L) <= 0.015625L || fl < 1e16L || fl >= 1e17L) {
        return -1;
    }
    *e = ex;
    *d = (uint64_t)fl + (f > 0.5L ? 1u : 0u);
    return 0;
#else
    (void)ax;
    (void)e;
    (void)d;
    return -1;
#endif
}

/* The four digits of v < 10^4 into p, two at a time. */
static inline void four_digits(uint32_t v, char *p)
{
    memcpy(p, PAIRS + 2 * (v / 100u), 2);
    memcpy(p + 2, PAIRS + 2 * (v % 100u), 2);
}

/* The 17 digits of d (10^16 <= d < 10^17) into dig: the first, then four groups of four (chains
 * that do not wait on each other); the number of significant digits left once trailing zeros go. */
static inline int digit_chars(uint64_t d, char *dig)
{
    const uint64_t r = d % E16;
    const uint32_t hi = (uint32_t)(r / UINT64_C(100000000)), lo = (uint32_t)(r % UINT64_C(100000000));
    dig[0] = (char)('0' + (int)(d / E16));
    four_digits(hi / 10000u, dig + 1);
    four_digits(hi % 10000u, dig + 5);
    four_digits(lo / 10000u, dig + 9);
    four_digits(lo % 10000u, dig + 13);
    int nd = 17;
    while (nd > 1 && dig[nd - 1] == '0') {
        nd--;
    }
    return nd;
}

/* The nd digits dig as d.ddde+XX (exponent e, at least two digits) at p; the end. */
static char *exponent_layout(const char *dig, int nd, int e, char *p)
{
    *p++ = dig[0];
    if (nd > 1) {
        *p++ = '.';
        memcpy(p, dig + 1, 16); /* all 16, the ones past nd overwritten or past the cell */
        p += nd - 1;
    }
    *p++ = 'e';
    *p++ = e < 0 ? '-' : '+';
    e = e < 0 ? -e : e;
    if (e >= 100) {
        *p++ = (char)('0' + e / 100);
    }
    *p++ = (char)('0' + (e / 10) % 10);
    *p++ = (char)('0' + e % 10);
    return p;
}

/* The nd digits dig (40 bytes, 17 digits) in fixed notation (exponent -4 <= e < 17) at p, whole
 * groups of digits copied (the ones past the cell's end are overwritten by the next cell, or
 * past the text); the end. */
static char *fixed_layout(const char *dig, int nd, int e, char *p)
{
    if (e >= 0) {
        memcpy(p, dig, 17);
        p += e + 1;
        if (nd > e + 1) {
            *p = '.';
            memcpy(p + 1, dig + e + 1, 16);
            p += nd - e;
        }
        return p;
    }
    memcpy(p, "0.000", 5);
    p += 1 - e; /* "0." and -e - 1 zeros */
    memcpy(p, dig, 17);
    return p + nd;
}

/* '%.17g' % x of a zero, an infinity or a NaN into out ("0", "-0", "inf", "-inf", "nan": CPython's
 * text, a NaN's sign not written); the number of characters, 0 for any other x. */
static int g17_special(double x, char *out)
{
    const char *t;
    if (x == 0.0) {
        t = signbit(x) ? "-0" : "0";
    }
    else if (isnan(x)) {
        t = "nan";
    }
    else if (isinf(x)) {
        t = x > 0 ? "inf" : "-inf";
    }
    else {
        return 0;
    }
    size_t n = strlen(t);
    memcpy(out, t, n);
    return (int)n;
}

/* '%.17g' % x into out from its 17 digits d and decimal exponent e (digits17's); the number of
 * characters. */
static int g17_digits(double x, int e, uint64_t d, char *out)
{
    if (d == E17) { /* rounded up to the next power of ten */
        d = E16;
        e += 1;
    }
    char dig[40]; /* 17 digits, and room for fixed_layout's whole copies */
    int nd = digit_chars(d, dig);
    char *p = out;
    *p = '-';
    p += signbit(x) != 0; /* x < 0 here (no zero): no branch on a sign as likely as not */
    p = (e < -4 || e >= 17) ? exponent_layout(dig, nd, e, p) : fixed_layout(dig, nd, e, p);
    return (int)(p - out);
}

/* '%.17g' % x into out (at least CELL_MAX bytes), the GIL held; the number of characters, or -1. */
static int g17(double x, char *out)
{
    int e;
    uint64_t d;
    if (digits17(fabs(x), &e, &d) == 0) {
        return g17_digits(x, e, d, out);
    }
    int n = g17_special(x, out);
    return n > 0 ? n : g17_cpython(x, out);
}

/* str(v) of an int64 into out; the number of characters. */
static int int_text(int64_t v, char *out)
{
    char tmp[24];
    int n = 0;
    uint64_t u = v < 0 ? (uint64_t)0 - (uint64_t)v : (uint64_t)v;
    do {
        tmp[n++] = (char)('0' + (int)(u % 10u));
        u /= 10u;
    } while (u != 0);
    int len = 0;
    if (v < 0) {
        out[len++] = '-';
    }
    while (n > 0) {
        out[len++] = tmp[--n];
    }
    return len;
}

/* A byte buffer: one that grows (the raw allocator: it grows without the GIL), or, fixed, the
 * room of a bytes object sized beforehand. */
typedef struct {
    char *data;
    size_t len, cap;
    int fixed;
} Buffer;

/* Room for more bytes in b: 0, or -1 (out of memory, or a fixed buffer full; no exception set,
 * the GIL may not be held). */
static int reserve(Buffer *b, size_t more)
{
    if (b->len + more <= b->cap) {
        return 0;
    }
    if (b->fixed) {
        return -1;
    }
    size_t cap = b->cap ? b->cap : 1 << 16;
    while (cap < b->len + more) {
        cap *= 2;
    }
    char *data = PyMem_RawRealloc(b->data, cap);
    if (data == NULL) {
        return -1;
    }
    b->data = data;
    b->cap = cap;
    return 0;
}

PyDoc_STRVAR(g17_doc, "g17(x: float) -> str\n\n'%.17g' % x, formatted as format_rows formats a float.");

static PyObject *py_g17(PyObject *Py_UNUSED(module), PyObject *arg)
{
    double x = PyFloat_AsDouble(arg);
    if (x == -1.0 && PyErr_Occurred()) {
        return NULL;
    }
    char cell[CELL_MAX];
    int n = g17(x, cell);
    if (n < 0) {
        return NULL;
    }
    return PyUnicode_FromStringAndSize(cell, n);
}

/* One column of format_rows: a float64 ('f') or int64 ('i') array (view held), or a list of str
 * ('s': the UTF-8 text and length of rows start..stop, taken with the GIL; the list keeps them
 * alive); const_len >= 0 where every row of an array column is the same value, whose text is
 * const_text. */
typedef struct {
    Py_buffer view;
    char kind;
    const char **text;
    Py_ssize_t *len;
    int const_len;
    char const_text[CELL_MAX];
} Column;

/* Column c of format_rows into col, at least stop rows long; 0, or -1 with an exception set (and
 * nothing held). */
static int take_column(PyObject *obj, Py_ssize_t c, Py_ssize_t start, Py_ssize_t stop, Column *col)
{
    if (PyList_Check(obj)) {
        col->kind = 's';
        if (PyList_GET_SIZE(obj) < stop) {
            PyErr_Format(PyExc_ValueError, "format_rows: column %zd has %zd rows, not %zd", c, PyList_GET_SIZE(obj), stop);
            return -1;
        }
        col->text = PyMem_Malloc((size_t)(stop - start + 1) * sizeof(char *));
        col->len = PyMem_Malloc((size_t)(stop - start + 1) * sizeof(Py_ssize_t));
        if (col->text == NULL || col->len == NULL) {
            PyErr_NoMemory();
            return -1;
        }
        for (Py_ssize_t r = start; r < stop; r++) {
            PyObject *s = PyList_GET_ITEM(obj, r);
            col->text[r - start] = PyUnicode_Check(s) ? PyUnicode_AsUTF8AndSize(s, &col->len[r - start]) : NULL;
            if (col->text[r - start] == NULL) {
                if (!PyErr_Occurred()) {
                    PyErr_Format(PyExc_TypeError, "format_rows: column %zd row %zd is not a str", c, r);
                }
                return -1;
            }
        }
        return 0;
    }
    if (PyObject_GetBuffer(obj, &col->view, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT) < 0) {
        return -1;
    }
    Py_buffer *v = &col->view;
    int is_int = v->itemsize == sizeof(int64_t) && (strcmp(v->format, "q") == 0 ||
                                                     (strcmp(v->format, "l") == 0 && sizeof(long) == 8));
    if (v->ndim != 1 || v->itemsize != sizeof(double) || (strcmp(v->format, "d") != 0 && !is_int)) {
        PyBuffer_Release(v);
        PyErr_Format(PyExc_TypeError,
                     "format_rows: column %zd is not a 1-D float64 or int64 array or a list of str", c);
        return -1;
    }
    if (v->shape[0] < stop) {
        PyBuffer_Release(v);
        PyErr_Format(PyExc_ValueError, "format_rows: column %zd has %zd rows, not %zd", c, v->shape[0], stop);
        return -1;
    }
    col->kind = is_int ? 'i' : 'f';
    return 0;
}

/* The one cell text of rows start..stop of an array column if every row holds the same bits there
 * (into col->const_text): its length, or -1 where the rows differ (or there are fewer than two),
 * -2 with an exception set. GIL held. */
static int constant_text(Column *col, Py_ssize_t start, Py_ssize_t stop)
{
    if (col->kind == 's' || stop - start < 2) {
        return -1;
    }
    const uint64_t *bits = (const uint64_t *)col->view.buf;
    for (Py_ssize_t r = start + 1; r < stop; r++) {
        if (bits[r] != bits[start]) {
            return -1;
        }
    }
    if (col->kind == 'i') {
        return int_text(((const int64_t *)col->view.buf)[start], col->const_text);
    }
    int n = g17(((const double *)col->view.buf)[start], col->const_text);
    return n < 0 ? -2 : n;
}

/* '%.17g' % x into out without the GIL: CPython's formatter, for the values digits17 does not
 * settle, with the GIL taken back for the call (*ts: this thread's saved state); -1 as g17. */
static int g17_released(double x, char *out, PyThreadState **ts)
{
    int e;
    uint64_t d;
    if (digits17(fabs(x), &e, &d) == 0) {
        return g17_digits(x, e, d, out);
    }
    int n = g17_special(x, out);
    if (n > 0) {
        return n;
    }
    PyEval_RestoreThread(*ts);
    n = g17_cpython(x, out);
    *ts = PyEval_SaveThread();
    return n;
}

/* Rows of a tile: the array columns' values of this many rows are copied together first (each
 * column read in sequence), so that a row's cells come from one small buffer, not from m places
 * far apart in memory. */
#define TILE 64

/* Cell c of row r (value v: its bits, of an array column) appended to out, room reserved for a
 * cell; the number of characters, or -1 with an exception set by CPython's formatter. */
static int append_cell(char *p, const Column *col, uint64_t v, Py_ssize_t r, Py_ssize_t start, PyThreadState **ts)
{
    if (col->const_len >= 0) {
        memcpy(p, col->const_text, (size_t)col->const_len);
        return col->const_len;
    }
    if (col->kind == 'f') {
        double x;
        memcpy(&x, &v, sizeof x);
        return g17_released(x, p, ts);
    }
    if (col->kind == 'i') {
        return int_text((int64_t)v, p);
    }
    memcpy(p, col->text[r - start], (size_t)col->len[r - start]);
    return (int)col->len[r - start];
}

/* Rows start..stop of the m columns appended to out, the GIL released (*ts), TILE rows at a time
 * (tile: room for TILE * m values). 0; -1 out of memory (no exception set); -2 with an exception
 * set by CPython's formatter. */
static int append_rows(Buffer *out, const Column *cols, Py_ssize_t m, Py_ssize_t start, Py_ssize_t stop,
                       uint64_t *tile, PyThreadState **ts)
{
    for (Py_ssize_t r0 = start; r0 < stop; r0 += TILE) {
        const Py_ssize_t k = stop - r0 < TILE ? stop - r0 : TILE;
        for (Py_ssize_t c = 0; c < m; c++) {
            if (cols[c].kind != 's' && cols[c].const_len < 0) {
                const uint64_t *src = (const uint64_t *)cols[c].view.buf + r0;
                for (Py_ssize_t i = 0; i < k; i++) {
                    tile[i * m + c] = src[i];
                }
            }
        }
        for (Py_ssize_t i = 0; i < k; i++) {
            const Py_ssize_t r = r0 + i;
            size_t need = (size_t)m * (CELL_MAX + 1) + 1;
            for (Py_ssize_t c = 0; c < m; c++) {
                need += cols[c].kind == 's' ? (size_t)cols[c].len[r - start] : 0;
            }
            if (reserve(out, need) < 0) {
                return -1;
            }
            for (Py_ssize_t c = 0; c < m; c++) {
                int n = append_cell(out->data + out->len, &cols[c], tile[i * m + c], r, start, ts);
                if (n < 0) {
                    return -2;
                }
                out->len += (size_t)n;
                out->data[out->len++] = c + 1 < m ? ',' : '\n';
            }
            if (m == 0) {
                out->data[out->len++] = '\n';
            }
        }
    }
    return 0;
}

PyDoc_STRVAR(format_rows_doc,
             "format_rows(columns, start, stop) -> bytes\n\n"
             "Rows start..stop of the CSV: each row's cells joined by ',' and ended by '\\n'. Each column\n"
             "is a C-contiguous 1-D float64 array (a cell is '%.17g' % x), int64 array (str(v)) or a list\n"
             "of str (the str, UTF-8), each at least stop long. The rows are formatted with the GIL\n"
             "released (the columns must not change meanwhile), so threads may format blocks at once.");

/* The rows of format_rows once its m columns are taken: the result, or NULL with an exception set. */
/* The most bytes rows start..stop of the m columns take (a float's text is at most 24 characters,
 * an int64's 20), with the room append_rows asks for beyond the last row's start. */
static size_t rows_bound(const Column *cols, Py_ssize_t m, Py_ssize_t start, Py_ssize_t stop)
{
    size_t row = (size_t)m + 1, total = (size_t)m * (CELL_MAX + 1) + 1;
    for (Py_ssize_t c = 0; c < m; c++) {
        if (cols[c].kind == 's') {
            for (Py_ssize_t r = start; r < stop; r++) {
                total += (size_t)cols[c].len[r - start];
            }
        }
        else {
            row += cols[c].const_len >= 0 ? (size_t)cols[c].const_len : (cols[c].kind == 'f' ? 24u : 20u);
        }
    }
    return total + row * (size_t)(stop - start);
}

/* The rows of format_rows once its m columns are taken, formatted straight into the bytes object
 * returned (sized by rows_bound, then cut to the text); NULL with an exception set. */
static PyObject *formatted(Column *cols, Py_ssize_t m, Py_ssize_t start, Py_ssize_t stop)
{
    for (Py_ssize_t c = 0; c < m; c++) {
        if ((cols[c].const_len = constant_text(&cols[c], start, stop)) == -2) {
            return NULL;
        }
    }
    const size_t bound = rows_bound(cols, m, start, stop);
    PyObject *result = PyBytes_FromStringAndSize(NULL, (Py_ssize_t)bound);
    uint64_t *tile = PyMem_RawMalloc((size_t)TILE * (size_t)(m ? m : 1) * sizeof(uint64_t));
    int rc = -1;
    Buffer out = {result ? PyBytes_AS_STRING(result) : NULL, 0, bound, 1};
    if (result != NULL && tile != NULL) {
        PyThreadState *ts = PyEval_SaveThread();
        rc = append_rows(&out, cols, m, start, stop, tile, &ts);
        PyEval_RestoreThread(ts);
    }
    PyMem_RawFree(tile);
    if (rc == 0) {
        _PyBytes_Resize(&result, (Py_ssize_t)out.len); /* NULL with an exception set if it fails */
        return result;
    }
    Py_XDECREF(result);
    if (rc == -1 && !PyErr_Occurred()) {
        PyErr_SetString(tile == NULL ? PyExc_MemoryError : PyExc_SystemError,
                        "_csv17: out of memory, or the rows longer than their bound");
    }
    return NULL;
}

static PyObject *py_format_rows(PyObject *Py_UNUSED(module), PyObject *args)
{
    PyObject *columns;
    Py_ssize_t start, stop;
    if (!PyArg_ParseTuple(args, "Onn:format_rows", &columns, &start, &stop)) {
        return NULL;
    }
    PyObject *seq = PySequence_Fast(columns, "format_rows: columns must be a sequence");
    if (seq == NULL) {
        return NULL;
    }
    Py_ssize_t m = PySequence_Fast_GET_SIZE(seq);
    PyObject **items = PySequence_Fast_ITEMS(seq);
    Column *cols = PyMem_Calloc(m ? (size_t)m : 1u, sizeof(Column));
    PyObject *result = NULL;
    Py_ssize_t got = 0; /* columns taken: cols[0..got) hold a view or text arrays */
    if (cols == NULL) {
        PyErr_NoMemory();
    }
    else if (start < 0 || stop < start) {
        PyErr_Format(PyExc_ValueError, "format_rows: rows %zd..%zd", start, stop);
    }
    else {
        while (got < m && take_column(items[got], got, start, stop, &cols[got]) == 0) {
            got++;
        }
        if (got == m) {
            result = formatted(cols, m, start, stop);
        }
        else {
            got++; /* the failed column's text arrays are freed too (its view is not held) */
        }
    }
    for (Py_ssize_t c = 0; cols != NULL && c < got; c++) {
        if (cols[c].kind == 'f' || cols[c].kind == 'i') {
            PyBuffer_Release(&cols[c].view);
        }
        PyMem_Free(cols[c].text);
        PyMem_Free(cols[c].len);
    }
    PyMem_Free(cols);
    Py_DECREF(seq);
    return result;
}

static PyMethodDef methods[] = {
    {"g17", py_g17, METH_O, g17_doc},
    {"format_rows", py_format_rows, METH_VARARGS, format_rows_doc},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_csv17", "The CSV's rows with floats as CPython's '%.17g', in C (irb6_plan.formatting).",
    -1, methods, NULL, NULL, NULL, NULL,
};

PyMODINIT_FUNC PyInit__csv17(void)
{
    PyObject *m = PyModule_Create(&module);
    if (m != NULL && PyModule_AddIntConstant(m, "FAST_PATH", FAST_PATH) < 0) {
        Py_DECREF(m);
        return NULL;
    }
    return m;
}
