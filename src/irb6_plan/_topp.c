/* irb6_plan._topp: the sequential passes of the time-optimal law (irb6_plan.servo.topp) in C.
 *
 * reachability(c, e, a, x_max, ds) -> bytearray
 *     topp.reachability's x = ṡ² [1/s²] at the N + 1 grid points, as N + 1 native float64 (the
 *     caller views them with numpy.frombuffer): c, e float64 (N, R), a (R,), x_max (N + 1,),
 *     ds (N,) [path parameter], each C-contiguous (anything else is a ValueError naming the
 *     argument). The GIL is released while it runs.
 * configure(tiny, no_bound, newton_steps, settled, at)
 *     topp.py's constants (set once at import: _TINY, _NO_BOUND, _NEWTON_STEPS, _SETTLED and the
 *     three points _AT of [0, 1] where the candidate lines are taken), declared there only.
 *
 * The algorithm is topp.py's, step for step: each row's lines (_lines), the static bound by
 * Newton steps from above (_static_bound: the first largest lower line and the first lowest
 * upper line, numpy's argmax and argmin, NaN first), the three candidate lines of a stage
 * (_candidates: the lowest at z = top·at[k], a NaN taken as +inf and an infinity as the largest
 * float, numpy's nan_to_num), the backward pass and the greedy forward pass (Python's min(): the
 * first of equals, a later value replacing only when it is smaller). What numpy evaluates for
 * every stage at once is evaluated here a stage at a time, in the same operations and order
 * (setup.py's -ffp-contract=off: no fused multiply-add), so x agrees with numpy's within
 * docs/performance.md's rule ("What is exact and what agrees"), tested, not promised to the bit.
 *
 * Why in C (measured 2026-12-18 in one run, load average 0.8-0.9 on two cores shared with other
 * work): servo(timing="fastest") of the workcell example solves the law 26 times on 2,000 to
 * 4,100 stages of 20 rows; the numpy code spends its time in per-call overheads (the Newton
 * steps over shrinking index sets, the (N, 20, 3) candidate arrays, the two Python loops over
 * the stages). Those 26 calls: numpy 0.344 s, C 0.026 s (x13.4); the whole servo 0.970 s ->
 * 0.553 s (x1.75, median of 3 alternated), the paper example's 0.347 s -> 0.274 s (x1.26); x is
 * the same to the bit on both examples' rows.
 */

#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

/* topp.py's constants (configure). */
static double tiny, no_bound, settled, at[3];
static long newton_steps;
static int configured = 0;

/* np.minimum, np.maximum: a NaN propagates. */
static inline double np_min(double v, double b) { return (isnan(v) || v < b) ? v : b; }
static inline double np_max(double v, double b) { return (isnan(v) || v > b) ? v : b; }

/* Python's min(p, q): p unless q < p. */
static inline double py_min(double p, double q) { return q < p ? q : p; }

/* np.nan_to_num(y, nan=inf): NaN -> +inf, +inf -> the largest float, -inf -> minus it. */
static inline double nan_to_inf(double y)
{
    if (isnan(y))
        return INFINITY;
    if (isinf(y))
        return y > 0 ? DBL_MAX : -DBL_MAX;
    return y;
}

/* One stage's rows (_lines): alpha[r], width[r] (u between alpha x - width and alpha x + width;
 * 0 and +inf where c = 0), and the bound on x of the rows with c = 0 (+inf if none). */
static double stage_lines(const double *c, const double *e, const double *a, Py_ssize_t R, double *alpha,
                          double *width)
{
    double x_only = INFINITY;
    for (Py_ssize_t r = 0; r < R; r++) {
        const double ac = fabs(c[r]);
        if (ac > tiny) {
            alpha[r] = -e[r] / c[r];
            width[r] = a[r] / ac;
        } else {
            alpha[r] = 0.0;
            width[r] = INFINITY;
            const double ee = fabs(e[r]);
            x_only = np_min(x_only, ee > tiny ? a[r] / ee : INFINITY);
        }
    }
    return x_only;
}

/* The first index of the largest of the lower lines slope[r] x - width[r] (lower) or of the
 * smallest of the upper lines slope[r] x + width[r], a NaN first (numpy's argmax, argmin); its
 * value into *val. */
static Py_ssize_t arg_extreme(const double *slope, const double *width, int lower, Py_ssize_t R, double x,
                              double *val)
{
    Py_ssize_t best = 0;
    double bv = slope[0] * x + (lower ? -width[0] : width[0]);
    for (Py_ssize_t r = 1; r < R && !isnan(bv); r++) {
        const double v = slope[r] * x + (lower ? -width[r] : width[r]);
        if (isnan(v) || (lower ? v > bv : v < bv)) {
            best = r;
            bv = v;
        }
    }
    *val = bv;
    return best;
}

/* _static_bound of one stage: the largest x <= start that the rows' lower lines and the floor
 * line u = -x/2Δ (half_inv = 1/2Δ) allow below every upper line, by Newton steps from above. */
static double static_bound(const double *alpha, const double *width, Py_ssize_t R, double half_inv, double start)
{
    double x = start;
    for (long step = 0; step < newton_steps; step++) {
        double lo, up, lo_slope;
        const Py_ssize_t lm = arg_extreme(alpha, width, 1, R, x, &lo);
        const double floor_lo = -half_inv * x + 0.0;
        if (!isnan(lo) && (isnan(floor_lo) || floor_lo > lo)) {
            lo = floor_lo;
            lo_slope = -half_inv;
        } else {
            lo_slope = alpha[lm];
        }
        const Py_ssize_t um = arg_extreme(alpha, width, 0, R, x, &up);
        const double f = lo - up, slope = lo_slope - alpha[um];
        if (!(f > settled * fabs(x) && slope > 0))
            break;
        x = np_max(x - f / slope, 0.0);
    }
    return x;
}

/* _candidates of one stage: of the lines y = slope[r] z + offset[r], the lowest at z = top·at[k]
 * (the first of equals), as (slope, offset) pairs into out[k], out[3 + k]. */
static void candidates(const double *slope, const double *offset, Py_ssize_t R, double top, double out[6])
{
    for (int k = 0; k < 3; k++) {
        const double z = top * at[k];
        Py_ssize_t low = 0;
        double yl = nan_to_inf(slope[0] * z + offset[0]);
        for (Py_ssize_t r = 1; r < R; r++) {
            const double y = nan_to_inf(slope[r] * z + offset[r]);
            if (y < yl) {
                low = r;
                yl = y;
            }
        }
        out[k] = slope[low];
        out[3 + k] = offset[low];
    }
}

/* The backward pass's lines of one stage: the next stage's bound u = (h - x)/2Δ against each row's
 * lower line, x <= g h + b (g = 0, b = +inf where they do not cross). alpha and width are
 * overwritten with g and b. */
static void backward_lines(double *alpha, double *width, Py_ssize_t R, double half_inv)
{
    for (Py_ssize_t r = 0; r < R; r++) {
        const double kd = alpha[r] + half_inv;
        const int pos = kd > 0;
        alpha[r] = pos ? half_inv / kd : 0.0;
        width[r] = pos ? width[r] / kd : INFINITY;
    }
}

typedef struct {
    const double *c, *e, *a, *x_max, *ds;
    Py_ssize_t N, R;
    double *x;                    /* N + 1, out: the backward pass's bounds, then x */
    double *stat, *alpha, *width; /* N, R, R: scratch */
} Passes;

/* topp.reachability in full: the static bounds, the backward pass into x (the controllable sets'
 * upper ends), then the forward pass over them, in place. */
static void run_passes(const Passes *p)
{
    const Py_ssize_t N = p->N, R = p->R;
    for (Py_ssize_t i = 0; i < N; i++) {
        const double x_only = stage_lines(p->c + i * R, p->e + i * R, p->a, R, p->alpha, p->width);
        const double start = np_min(np_max(np_min(p->x_max[i], x_only), 0.0), no_bound);
        p->stat[i] = static_bound(p->alpha, p->width, R, 1.0 / (2 * p->ds[i]), start);
    }
    double h = 0.0, ln[6];
    p->x[N] = 0.0;
    for (Py_ssize_t i = N - 1; i >= 0; i--) {
        const double half_inv = 1.0 / (2 * p->ds[i]);
        stage_lines(p->c + i * R, p->e + i * R, p->a, R, p->alpha, p->width);
        backward_lines(p->alpha, p->width, R, half_inv);
        candidates(p->alpha, p->width, R, np_min(i + 1 < N ? p->stat[i + 1] : 0.0, DBL_MAX), ln);
        h = py_min(py_min(py_min(p->stat[i], ln[0] * h + ln[3]), ln[1] * h + ln[4]), ln[2] * h + ln[5]);
        h = p->x[i] = h > 0.0 ? h : 0.0;
    }
    double xi = 0.0;
    p->x[0] = 0.0;
    for (Py_ssize_t i = 0; i < N; i++) {
        const double step = 2 * p->ds[i], hi = p->x[i + 1];
        stage_lines(p->c + i * R, p->e + i * R, p->a, R, p->alpha, p->width);
        candidates(p->alpha, p->width, R, np_min(p->stat[i], DBL_MAX), ln);
        const double u = py_min(py_min(py_min(ln[0] * xi + ln[3], ln[1] * xi + ln[4]), ln[2] * xi + ln[5]),
                                (hi - xi) / step);
        const double xn = xi + step * u;
        xi = p->x[i + 1] = py_min(xn > 0.0 ? xn : 0.0, hi);
    }
    p->x[N] = 0.0;
}

/* A read-only buffer of obj: float64 ("d"), ndim dimensions, C-contiguous; 0, or -1 with a
 * ValueError naming the argument (none held). */
static int float_view(PyObject *obj, Py_buffer *v, int ndim, const char *what)
{
    if (PyObject_GetBuffer(obj, v, PyBUF_RECORDS_RO) < 0) {
        PyErr_Clear();
        PyErr_Format(PyExc_ValueError, "reachability: %s is not an array (%s)", what, Py_TYPE(obj)->tp_name);
        return -1;
    }
    int ok = v->ndim == ndim && v->itemsize == 8 && v->format != NULL && strcmp(v->format, "d") == 0;
    Py_ssize_t size = 8;
    for (int d = ndim - 1; ok && d >= 0; d--) {
        ok = v->strides[d] == size || v->shape[d] < 2;
        size *= v->shape[d];
    }
    if (!ok) {
        PyErr_Format(PyExc_ValueError, "reachability: %s must be a C-contiguous float64 array of %d dimension%s "
                     "(got format '%s', %d dimensions)", what, ndim, ndim == 1 ? "" : "s",
                     v->format ? v->format : "B", v->ndim);
        PyBuffer_Release(v);
        return -1;
    }
    return 0;
}

static void release_views(Py_buffer *v, int n)
{
    for (int i = 0; i < n; i++)
        PyBuffer_Release(&v[i]);
}

/* The five arguments' buffers, their shapes checked against each other: 0, or -1 with a
 * ValueError (none held). */
static int take_views(PyObject *const *obj, Py_buffer *v)
{
    static const char *const names[5] = {"c", "e", "a", "x_max", "ds"};
    static const int ndim[5] = {2, 2, 1, 1, 1};
    for (int k = 0; k < 5; k++) {
        if (float_view(obj[k], &v[k], ndim[k], names[k]) < 0) {
            release_views(v, k);
            return -1;
        }
    }
    const Py_ssize_t N = v[0].shape[0], R = v[0].shape[1];
    if (v[1].shape[0] != N || v[1].shape[1] != R || v[2].shape[0] != R || v[3].shape[0] != N + 1
        || v[4].shape[0] != N || R < 1) {
        PyErr_Format(PyExc_ValueError, "reachability: shapes c (N, R), e (N, R), a (R,), x_max (N + 1,), ds (N,) "
                     "with R >= 1; got c (%zd, %zd), e (%zd, %zd), a (%zd,), x_max (%zd,), ds (%zd,)", N, R,
                     v[1].shape[0], v[1].shape[1], v[2].shape[0], v[3].shape[0], v[4].shape[0]);
        release_views(v, 5);
        return -1;
    }
    return 0;
}

static PyObject *reachability(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    (void)self;
    if (nargs != 5) {
        PyErr_Format(PyExc_TypeError, "reachability(c, e, a, x_max, ds) takes 5 arguments (%zd given)", nargs);
        return NULL;
    }
    if (!configured) {
        PyErr_SetString(PyExc_RuntimeError, "reachability: configure() was not called (irb6_plan.servo.topp does)");
        return NULL;
    }
    Py_buffer v[5];
    if (take_views(args, v) < 0)
        return NULL;
    const Py_ssize_t N = v[0].shape[0], R = v[0].shape[1];
    PyObject *out = PyByteArray_FromStringAndSize(NULL, (N + 1) * (Py_ssize_t)sizeof(double));
    double *scratch = out != NULL ? PyMem_Malloc((size_t)(N + 2 * R) * sizeof(double)) : NULL;
    if (scratch == NULL) {
        release_views(v, 5);
        Py_XDECREF(out);
        return out != NULL ? PyErr_NoMemory() : NULL;
    }
    Passes p = {v[0].buf, v[1].buf, v[2].buf, v[3].buf, v[4].buf, N, R, (double *)PyByteArray_AS_STRING(out),
                scratch, scratch + N, scratch + N + R};
    Py_BEGIN_ALLOW_THREADS
    run_passes(&p);
    Py_END_ALLOW_THREADS
    PyMem_Free(scratch);
    release_views(v, 5);
    return out;
}

static PyObject *configure(PyObject *self, PyObject *args)
{
    (void)self;
    double t, nb, st, a0, a1, a2;
    long steps;
    if (!PyArg_ParseTuple(args, "ddld(ddd):configure", &t, &nb, &steps, &st, &a0, &a1, &a2))
        return NULL;
    if (steps < 0) {
        PyErr_SetString(PyExc_ValueError, "configure: newton_steps must be >= 0");
        return NULL;
    }
    tiny = t;
    no_bound = nb;
    newton_steps = steps;
    settled = st;
    at[0] = a0;
    at[1] = a1;
    at[2] = a2;
    configured = 1;
    Py_RETURN_NONE;
}

static PyMethodDef methods[] = {
    {"reachability", (PyCFunction)(void (*)(void))reachability, METH_FASTCALL,
     "reachability(c, e, a, x_max, ds): irb6_plan.servo.topp.reachability's x = sdot^2 [1/s^2] at the N + 1 grid "
     "points, as a bytearray of N + 1 float64 (c, e (N, R), a (R,), x_max (N + 1,), ds (N,): C-contiguous float64)."},
    {"configure", configure, METH_VARARGS,
     "configure(tiny, no_bound, newton_steps, settled, at): irb6_plan.servo.topp's constants (once, at import)."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_topp", "The sequential passes of the time-optimal law (irb6_plan.servo.topp) in C.", -1,
    methods, NULL, NULL, NULL, NULL,
};

PyMODINIT_FUNC PyInit__topp(void) { return PyModule_Create(&module); }
