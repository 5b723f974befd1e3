/* irb6_plan._check: the loops of the Pinocchio check (irb6_plan.pinocchio_model), which Python
 * would run one configuration at a time: the singular values of many small matrices (one-sided
 * Jacobi rotations of each matrix's columns, so the condition number is not squared), one call
 * of a function a row, its result and the arrays it updates collected (the computeFrameJacobian
 * pass), and each frame's position and rotation errors. The numpy code they replace is the
 * reference: tests/test_speedups.py runs the check on both, and both against numpy's SVD;
 * tests/test_native.py covers the refusals.
 */

#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include <float.h>
#include <math.h>
#include <stdint.h>
#include <string.h>

#define SV_MAX 8                   /* the largest m (rows) and p (columns) singular_values takes */
#define SV_SWEEPS 60               /* sweeps after which a matrix is left to the caller */
#define SV_TOL (8.0 * DBL_EPSILON) /* two columns are orthogonal where |a_j.a_k| <= SV_TOL |a_j| |a_k| */
#define SV_BIG 0x1p+200            /* entries beyond this magnitude, or nonzero below SV_SMALL, are left */
#define SV_SMALL 0x1p-200          /* to the caller: the orthogonality test's fourth powers (ga², nn·nn)
                                      would overflow or underflow (2^±254 and beyond: 34 % off) */

#define SV_LANES 4 /* matrices rotated side by side (independent chains of sqrt and div the CPU overlaps) */

/* The state of SV_LANES matrices under one-sided Jacobi rotations: u[j][i][l], column j, row i of
 * lane l's matrix; nn[j][l] the columns' squared norms. A lane that is not `live` (done, left, or
 * no matrix) gets the identity rotation (c = 1, s = 0: its values unchanged to the bit). */
typedef struct {
    double u[SV_MAX][SV_MAX][SV_LANES];
    double nn[SV_MAX][SV_LANES];
    int live[SV_LANES];
} Lanes;

/* Lane l's matrix a (m x p, row-major) into L; 0, or -1 where it is left to the caller (an entry not
 * finite or out of SV_SMALL..SV_BIG: their squares would overflow or lose digits; the lane then
 * holds zeros and is not live). */
static int load_lane(Lanes *L, int l, const double *a, Py_ssize_t m, Py_ssize_t p)
{
    double big = 0.0;
    int ok = 1;
    for (Py_ssize_t i = 0; i < m; i++) {
        for (Py_ssize_t j = 0; j < p; j++) {
            double x = a[i * p + j];
            ok &= isfinite(x) != 0;
            big = ok ? fmax(big, fabs(x)) : big;
            L->u[j][i][l] = x;
        }
    }
    ok &= !(big > SV_BIG || (big > 0.0 && big < SV_SMALL));
    if (!ok) {
        for (Py_ssize_t i = 0; i < m; i++) {
            for (Py_ssize_t j = 0; j < p; j++) {
                L->u[j][i][l] = 0.0;
            }
        }
    }
    L->live[l] = ok;
    return ok ? 0 : -1;
}

/* One Jacobi rotation of columns j and k in every live lane: none in a lane where the two are
 * orthogonal to SV_TOL already, else the one that makes them orthogonal, the squared norms
 * updated by its exact effect. Returns the lanes rotated, a bit each. */
static int rotate_pair(Lanes *L, Py_ssize_t j, Py_ssize_t k, Py_ssize_t m)
{
    double ga[SV_LANES], c[SV_LANES], s[SV_LANES], t[SV_LANES];
    int rot = 0;
    for (int l = 0; l < SV_LANES; l++) {
        ga[l] = 0.0;
    }
    for (Py_ssize_t i = 0; i < m; i++) {
        for (int l = 0; l < SV_LANES; l++) {
            ga[l] += L->u[j][i][l] * L->u[k][i][l];
        }
    }
    for (int l = 0; l < SV_LANES; l++) { /* in range (SV_SMALL..SV_BIG): no overflow */
        rot |= (L->live[l] && !(ga[l] * ga[l] <= (SV_TOL * SV_TOL) * L->nn[j][l] * L->nn[k][l])) << l;
    }
    if (!rot) {
        return 0;
    }
    for (int l = 0; l < SV_LANES; l++) {
        t[l] = 0.0, c[l] = 1.0, s[l] = 0.0; /* the identity, where not turned */
        if ((rot >> l) & 1) {
            double zeta = (L->nn[k][l] - L->nn[j][l]) / (2.0 * ga[l]);
            t[l] = fabs(zeta) > 1e150 ? 0.5 / zeta : copysign(1.0, zeta) / (fabs(zeta) + sqrt(1.0 + zeta * zeta));
            c[l] = 1.0 / sqrt(1.0 + t[l] * t[l]);
            s[l] = c[l] * t[l];
        }
    }
    double *restrict x = L->u[j][0], *restrict y = L->u[k][0]; /* j != k: two columns apart */
    for (Py_ssize_t i = 0; i < m * SV_LANES; i += SV_LANES) {
        for (int l = 0; l < SV_LANES; l++) {
            double a = x[i + l], b = y[i + l];
            x[i + l] = c[l] * a - s[l] * b;
            y[i + l] = s[l] * a + c[l] * b;
        }
    }
    for (int l = 0; l < SV_LANES; l++) {
        L->nn[j][l] -= t[l] * ga[l]; /* t = 0 where not turned: unchanged */
        L->nn[k][l] += t[l] * ga[l];
    }
    return rot;
}

/* The squared norms of every lane's columns, afresh, into L->nn. */
static void column_norms(Lanes *L, Py_ssize_t m, Py_ssize_t p)
{
    for (Py_ssize_t j = 0; j < p; j++) {
        double ss[SV_LANES] = {0.0};
        for (Py_ssize_t i = 0; i < m; i++) {
            for (int l = 0; l < SV_LANES; l++) {
                ss[l] += L->u[j][i][l] * L->u[j][i][l];
            }
        }
        for (int l = 0; l < SV_LANES; l++) {
            L->nn[j][l] = ss[l];
        }
    }
}

/* The singular values of up to SV_LANES m x p matrices a[l] (row-major, p <= m <= SV_MAX) into
 * sv[l], largest first, by one-sided Jacobi (Hestenes) rotations of each one's columns: each pair is
 * rotated until every two columns are orthogonal to SV_TOL; the singular values are then the
 * columns' norms. The rotations are orthogonal and act on the matrix itself, not on its Gram
 * matrix, so the values' error is a few eps times the largest, whatever the conditioning (no
 * squared condition number). The lanes run side by side, each exactly as it would alone (a lane
 * done is rotated by the identity). ok[l]: 0, or -1 where matrix l is left to the caller (an entry
 * not finite or out of SV_SMALL..SV_BIG, or no convergence within SV_SWEEPS). */
static void jacobi_sv(const double *const *a, int lanes, Py_ssize_t m, Py_ssize_t p, double *const *sv, int *ok)
{
    Lanes L;
    for (int l = 0; l < SV_LANES; l++) {
        ok[l] = l < lanes ? load_lane(&L, l, a[l], m, p) : -1;
        if (l >= lanes) {
            load_lane(&L, l, a[0], m, p);
            L.live[l] = 0;
        }
    }
    int live = 0;
    for (int l = 0; l < SV_LANES; l++) {
        live |= L.live[l] << l;
    }
    for (int sweep = 0; sweep < SV_SWEEPS && live; sweep++) {
        int rotated = 0;
        column_norms(&L, m, p);
        for (Py_ssize_t j = 0; j + 1 < p; j++) {
            for (Py_ssize_t k = j + 1; k < p; k++) {
                rotated |= rotate_pair(&L, j, k, m);
            }
        }
        live = rotated; /* a lane with a sweep of no rotation is done: the next would be the same */
        for (int l = 0; l < SV_LANES; l++) {
            L.live[l] = (live >> l) & 1;
        }
    }
    column_norms(&L, m, p);
    for (int l = 0; l < lanes; l++) {
        if ((live >> l) & 1) {
            ok[l] = -1; /* still rotating after SV_SWEEPS */
        }
        if (ok[l] < 0) {
            continue;
        }
        for (Py_ssize_t j = 0; j < p; j++) {
            double v = sqrt(L.nn[j][l]);
            Py_ssize_t r = j;
            for (; r > 0 && sv[l][r - 1] < v; r--) { /* insertion: largest first */
                sv[l][r] = sv[l][r - 1];
            }
            sv[l][r] = v;
        }
    }
}

/* A float64 buffer of obj (C-contiguous where `contiguous`, writable where `writable`) with ndim
 * dimensions (any, if ndim < 0); 0, or -1 with an exception naming `what` (nothing held). */
static int float_buffer(PyObject *obj, Py_buffer *v, int ndim, int contiguous, int writable, const char *what)
{
    int flags = PyBUF_FORMAT | (contiguous ? PyBUF_C_CONTIGUOUS : PyBUF_STRIDES) | (writable ? PyBUF_WRITABLE : 0);
    if (PyObject_GetBuffer(obj, v, flags) < 0) {
        return -1;
    }
    if (v->itemsize != sizeof(double) || strcmp(v->format, "d") != 0 || (ndim >= 0 && v->ndim != ndim)) {
        PyBuffer_Release(v);
        PyErr_Format(PyExc_TypeError, "_check: %s must be a float64 array%s", what,
                     ndim == 3 ? " (n, m, p)" : ndim == 2 ? " (n, k)" : "");
        return -1;
    }
    return 0;
}

PyDoc_STRVAR(singular_values_doc,
             "singular_values(a, out) -> list[int]\n\n"
             "The singular values of each m x p matrix of a (n, m, p), C-contiguous float64, p <= m <= 8,\n"
             "largest first, into out (n, p), by one-sided Jacobi rotations (error a few eps times the largest\n"
             "value). Returns the rows left undone (an entry not finite or beyond 2**-200..2**200 in magnitude,\n"
             "or no convergence; their out rows are NaN) for the caller to compute otherwise.");

static PyObject *py_singular_values(PyObject *Py_UNUSED(module), PyObject *args)
{
    PyObject *ao, *oo;
    Py_buffer a, o;
    if (!PyArg_ParseTuple(args, "OO:singular_values", &ao, &oo) || float_buffer(ao, &a, 3, 1, 0, "a") < 0) {
        return NULL;
    }
    if (float_buffer(oo, &o, 2, 1, 1, "out") < 0) {
        PyBuffer_Release(&a);
        return NULL;
    }
    Py_ssize_t n = a.shape[0], m = a.shape[1], p = a.shape[2];
    PyObject *left = NULL;
    Py_ssize_t *undone = NULL, nu = 0;
    if (p > m || m > SV_MAX || o.shape[0] != n || o.shape[1] != p) {
        PyErr_Format(PyExc_ValueError, "singular_values: a is (%zd, %zd, %zd) and out (%zd, %zd): needs p <= m <= %d "
                     "and out (n, p)", n, m, p, o.shape[0], o.shape[1], SV_MAX);
    }
    else if ((undone = PyMem_Malloc((size_t)(n ? n : 1) * sizeof(Py_ssize_t))) == NULL) {
        PyErr_NoMemory();
    }
    else {
        const double *src = a.buf;
        double *dst = o.buf;
        Py_BEGIN_ALLOW_THREADS
        for (Py_ssize_t r0 = 0; r0 < n; r0 += SV_LANES) {
            const double *in[SV_LANES];
            double *res[SV_LANES];
            int ok[SV_LANES], lanes = n - r0 < SV_LANES ? (int)(n - r0) : SV_LANES;
            for (int l = 0; l < lanes; l++) {
                in[l] = src + (r0 + l) * m * p;
                res[l] = dst + (r0 + l) * p;
            }
            jacobi_sv(in, lanes, m, p, res, ok);
            for (int l = 0; l < lanes; l++) {
                if (ok[l] < 0) {
                    undone[nu++] = r0 + l;
                    for (Py_ssize_t j = 0; j < p; j++) {
                        res[l][j] = NAN;
                    }
                }
            }
        }
        Py_END_ALLOW_THREADS
        left = PyList_New(nu);
        for (Py_ssize_t i = 0; left != NULL && i < nu; i++) {
            PyObject *r = PyLong_FromSsize_t(undone[i]);
            if (r == NULL) {
                Py_CLEAR(left);
                break;
            }
            PyList_SET_ITEM(left, i, r);
        }
    }
    PyMem_Free(undone);
    PyBuffer_Release(&a);
    PyBuffer_Release(&o);
    return left;
}

/* The values of the float64 buffer v (any strides, at most 2 dimensions, else PyBuffer_ToContiguous),
 * in C order, into dst; count of them is v->len / 8. 0, or -1 with an exception set. */
static int copy_values(const Py_buffer *v, double *dst)
{
    const char *base = v->buf;
    if (v->ndim == 0) {
        dst[0] = *(const double *)base;
        return 0;
    }
    if (v->ndim == 1) {
        for (Py_ssize_t i = 0; i < v->shape[0]; i++) {
            dst[i] = *(const double *)(base + i * v->strides[0]);
        }
        return 0;
    }
    if (v->ndim == 2) {
        for (Py_ssize_t i = 0; i < v->shape[0]; i++) {
            for (Py_ssize_t j = 0; j < v->shape[1]; j++) {
                *dst++ = *(const double *)(base + i * v->strides[0] + j * v->strides[1]);
            }
        }
        return 0;
    }
    return PyBuffer_ToContiguous(dst, v, v->len, 'C');
}

#define WATCH_MAX 8 /* the most watched arrays of call_rows */

PyDoc_STRVAR(call_rows_doc,
             "call_rows(fn, args, x, q, out, watched) -> None\n\n"
             "For each row i of q (n, k), C-contiguous float64: copy it into x (k float64 values, C-contiguous,\n"
             "writable; an item of the tuple args), call fn(*args), copy its result (a float64 array of out's\n"
             "row size, any strides) into out[i] (out: C-contiguous float64, n rows; None: the result is\n"
             "dropped), then each (view, dest) pair of watched (at most 8): the float64 array view (any\n"
             "strides, s values, read after the call: memory fn updates) into dest[i] (C-contiguous, n rows\n"
             "of s). fn must not keep x. An exception of fn, or a signal's, stops the loop and is raised.");

typedef struct {
    Py_buffer x, q, out, view[WATCH_MAX], dest[WATCH_MAX];
    int has_x, has_q, has_out, nview, ndest;
} CallBuffers;

static void release_calls(CallBuffers *b)
{
    if (b->has_x) {
        PyBuffer_Release(&b->x);
    }
    if (b->has_q) {
        PyBuffer_Release(&b->q);
    }
    if (b->has_out) {
        PyBuffer_Release(&b->out);
    }
    for (int w = 0; w < b->nview; w++) {
        PyBuffer_Release(&b->view[w]);
    }
    for (int w = 0; w < b->ndest; w++) {
        PyBuffer_Release(&b->dest[w]);
    }
}

/* call_rows' arguments' buffers into b, checked against n = q's rows; 0, or -1 with an exception. */
static int take_calls(PyObject *fargs, PyObject *x, PyObject *q, PyObject *out, PyObject *watched, CallBuffers *b)
{
    int in_args = 0;
    for (Py_ssize_t i = 0; i < PyTuple_GET_SIZE(fargs); i++) {
        in_args |= PyTuple_GET_ITEM(fargs, i) == x;
    }
    if (!in_args) {
        PyErr_SetString(PyExc_ValueError, "call_rows: x must be one of args");
        return -1;
    }
    if (float_buffer(x, &b->x, -1, 1, 1, "x") < 0 || !(b->has_x = 1) || float_buffer(q, &b->q, 2, 1, 0, "q") < 0) {
        return -1;
    }
    b->has_q = 1;
    Py_ssize_t n = b->q.shape[0];
    if (b->q.shape[1] * (Py_ssize_t)sizeof(double) != b->x.len) {
        PyErr_Format(PyExc_ValueError, "call_rows: q's rows have %zd values, x %zd", b->q.shape[1], b->x.len / 8);
        return -1;
    }
    if (out != Py_None) {
        if (float_buffer(out, &b->out, -1, 1, 1, "out") < 0) {
            return -1;
        }
        b->has_out = 1;
        if (b->out.ndim < 1 || b->out.shape[0] != n) {
            PyErr_Format(PyExc_ValueError, "call_rows: out must have %zd rows", n);
            return -1;
        }
    }
    PyObject *seq = PySequence_Fast(watched, "call_rows: watched must be a sequence of (view, dest) pairs");
    if (seq == NULL) {
        return -1;
    }
    int rc = 0;
    Py_ssize_t nw = PySequence_Fast_GET_SIZE(seq);
    if (nw > WATCH_MAX) {
        PyErr_Format(PyExc_ValueError, "call_rows: at most %d watched arrays, not %zd", WATCH_MAX, nw);
        rc = -1;
    }
    for (Py_ssize_t w = 0; rc == 0 && w < nw; w++) {
        PyObject *pair = PySequence_Fast_GET_ITEM(seq, w);
        if (!PyTuple_Check(pair) || PyTuple_GET_SIZE(pair) != 2) {
            PyErr_SetString(PyExc_TypeError, "call_rows: watched must be a sequence of (view, dest) pairs");
            rc = -1;
        }
        else if (float_buffer(PyTuple_GET_ITEM(pair, 0), &b->view[w], -1, 0, 0, "a watched view") < 0) {
            rc = -1;
        }
        else if (b->nview++, float_buffer(PyTuple_GET_ITEM(pair, 1), &b->dest[w], -1, 1, 1, "a watched dest") < 0) {
            rc = -1;
        }
        else if (b->ndest++, b->dest[w].ndim < 1 || b->dest[w].shape[0] != n || b->dest[w].len != n * b->view[w].len) {
            PyErr_Format(PyExc_ValueError, "call_rows: watched dest %zd must have %zd rows of its view's size", w, n);
            rc = -1;
        }
    }
    Py_DECREF(seq);
    return rc;
}

static PyObject *py_call_rows(PyObject *Py_UNUSED(module), PyObject *args)
{
    PyObject *fn, *fargs, *x, *q, *out, *watched;
    if (!PyArg_ParseTuple(args, "OO!OOOO:call_rows", &fn, &PyTuple_Type, &fargs, &x, &q, &out, &watched)) {
        return NULL;
    }
    CallBuffers b;
    memset(&b, 0, sizeof b);
    int rc = take_calls(fargs, x, q, out, watched, &b);
    Py_ssize_t n = rc == 0 ? b.q.shape[0] : 0, k = rc == 0 ? b.q.shape[1] : 0;
    Py_ssize_t row = b.has_out ? b.out.len / (n ? n : 1) : 0;
    for (Py_ssize_t i = 0; rc == 0 && i < n; i++) {
        memcpy(b.x.buf, (const double *)b.q.buf + i * k, (size_t)k * sizeof(double));
        PyObject *res = PyObject_Call(fn, fargs, NULL);
        if (res == NULL) {
            rc = -1;
            break;
        }
        if (b.has_out) {
            Py_buffer r;
            if (float_buffer(res, &r, -1, 0, 0, "fn's result") < 0) {
                rc = -1;
            }
            else {
                if (r.len != row) {
                    PyErr_Format(PyExc_ValueError, "call_rows: fn gave %zd values, out's rows hold %zd", r.len / 8, row / 8);
                    rc = -1;
                }
                else {
                    rc = copy_values(&r, (double *)((char *)b.out.buf + i * row));
                }
                PyBuffer_Release(&r);
            }
        }
        Py_DECREF(res);
        for (int w = 0; rc == 0 && w < b.nview; w++) {
            rc = copy_values(&b.view[w], (double *)((char *)b.dest[w].buf + i * b.view[w].len));
        }
        if (rc == 0 && (i & 1023) == 1023) {
            rc = PyErr_CheckSignals();
        }
    }
    release_calls(&b);
    if (rc < 0) {
        return NULL;
    }
    Py_RETURN_NONE;
}

/* The distance of points p and q (3 values) and the angle [rad] of the rotation taking a to b (3x3,
 * row-major): of aᵀ·b, as atan2 of its skew part's norm and its trace term (full precision near 0
 * and π): irb6_plan.rotations.rotation_angle's formula, the reference. */
static void frame_error(const double *p, const double *q, const double *a, const double *b, double *dp, double *ang)
{
    double d0 = p[0] - q[0], d1 = p[1] - q[1], d2 = p[2] - q[2];
    *dp = sqrt(d0 * d0 + d1 * d1 + d2 * d2);
    double rel[3][3];
    for (int i = 0; i < 3; i++) {
        for (int j = 0; j < 3; j++) {
            rel[i][j] = a[i] * b[j] + a[3 + i] * b[3 + j] + a[6 + i] * b[6 + j];
        }
    }
    double c = (rel[0][0] + rel[1][1] + rel[2][2] - 1.0) / 2.0;
    c = c < -1.0 ? -1.0 : c > 1.0 ? 1.0 : c;
    double s0 = rel[2][1] - rel[1][2], s1 = rel[0][2] - rel[2][0], s2 = rel[1][0] - rel[0][1];
    *ang = atan2(0.5 * sqrt(s0 * s0 + s1 * s1 + s2 * s2), c);
}

PyDoc_STRVAR(frame_errors_doc,
             "frame_errors(p, q, a, b, dp, ang) -> None\n\n"
             "For each row i: dp[i] = |p[i] - q[i]| (points (n, 3)) and ang[i] the angle [rad] of the rotation\n"
             "taking a[i] to b[i] (rotations (n, 3, 3)), of a[i].T @ b[i]; every array C-contiguous float64,\n"
             "dp and ang (n,) writable. irb6_plan.rotations.rotation_angle's formula (the reference).");

static PyObject *py_frame_errors(PyObject *Py_UNUSED(module), PyObject *args)
{
    PyObject *o[6];
    Py_buffer v[6];
    static const char *what[6] = {"p", "q", "a", "b", "dp", "ang"};
    static const int ndim[6] = {2, 2, 3, 3, 1, 1};
    if (!PyArg_ParseTuple(args, "OOOOOO:frame_errors", &o[0], &o[1], &o[2], &o[3], &o[4], &o[5])) {
        return NULL;
    }
    int got = 0;
    for (; got < 6; got++) {
        if (float_buffer(o[got], &v[got], ndim[got], 1, got >= 4, what[got]) < 0) {
            break;
        }
    }
    Py_ssize_t n = got == 6 ? v[0].shape[0] : 0;
    int bad = got < 6;
    for (int w = 0; !bad && w < 6; w++) {
        bad = v[w].shape[0] != n || (ndim[w] > 1 && v[w].shape[1] != 3) || (ndim[w] > 2 && v[w].shape[2] != 3)
              || v[w].len != n * (Py_ssize_t)sizeof(double) * (w < 2 ? 3 : w < 4 ? 9 : 1);
    }
    if (got == 6 && bad) {
        PyErr_Format(PyExc_ValueError, "frame_errors: needs p, q (n, 3), a, b (n, 3, 3), dp, ang (n,) with n = %zd", n);
    }
    if (!bad) {
        const double *p = v[0].buf, *q = v[1].buf, *a = v[2].buf, *b = v[3].buf;
        double *dp = v[4].buf, *ang = v[5].buf;
        Py_BEGIN_ALLOW_THREADS
        for (Py_ssize_t i = 0; i < n; i++) {
            frame_error(p + 3 * i, q + 3 * i, a + 9 * i, b + 9 * i, dp + i, ang + i);
        }
        Py_END_ALLOW_THREADS
    }
    for (int w = 0; w < got; w++) {
        PyBuffer_Release(&v[w]);
    }
    if (bad) {
        return NULL;
    }
    Py_RETURN_NONE;
}

static PyMethodDef methods[] = {
    {"singular_values", py_singular_values, METH_VARARGS, singular_values_doc},
    {"call_rows", py_call_rows, METH_VARARGS, call_rows_doc},
    {"frame_errors", py_frame_errors, METH_VARARGS, frame_errors_doc},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_check", "The loops of the Pinocchio check in C (irb6_plan.pinocchio_model): "
    "singular values of many small matrices, one call of a function a row, and the errors of frames.",
    -1, methods, NULL, NULL, NULL, NULL,
};

PyMODINIT_FUNC PyInit__check(void)
{
    PyObject *m = PyModule_Create(&module);
    if (m != NULL && PyModule_AddIntConstant(m, "SV_MAX", SV_MAX) < 0) {
        Py_DECREF(m);
        return NULL;
    }
    return m;
}
