/* irb6_plan._ik1: the arithmetic of kinematics.inverse._inverse_kinematics_scalar (one pose,
 * all eight branches) in C, around numpy's arctan2, which Python still calls.
 *
 * prepare(T, tool, limits, robot, constraint_tol, limit_tol) -> bytes | None | NotImplemented
 *     T: the pose, a float64 array (4, 4) (any strides). The bytes hold the 28 atan2
 *     arguments (14 y, then 14 x, as float64) followed by the state finish() needs. None: an
 *     entry of T, or their sum, is not finite (the Python path then returns None too).
 *     NotImplemented: an input this module does not mirror exactly (a number that is not a
 *     float, l2 == 0, a pose that is not a float64 (4, 4) array): run the Python path.
 * finish(angles, state) -> (buf, valid, residual, reachable, flags, rot_err)
 *     angles: numpy's arctan2 of the 28 arguments, float64 (14,) [rad]; state: prepare()'s
 *     bytes. buf: a bytearray of 45 float64 (the eight solutions, then Θ' [rad]) and then 8
 *     bools (which solutions are valid); valid, reachable: bool; residual [m], rot_err:
 *     float; flags: int (SingularState).
 * batch_prepare(...), batch_finish(...): inverse_kinematics_batch's working branch for a
 *     chunk of poses, before and after numpy's arctan2 (see their comments below).
 * configure(rotation_tol, stretched, column_roll_aligned, roll_vertical, flange_on_axis,
 *     theta5_double): the module constants (set once at import).
 *
 * Every operation is the Python code's, in its order (built with -ffp-contract=off, so no
 * multiply-add is fused): Python's min/max/abs/comparison chains are written out, math.sqrt,
 * math.cos and math.sin are libm's as in C, and the one numpy call in the arithmetic
 * (np.hypot, where the wrist is on the column axis) is numpy's own, called back. */

#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <string.h>

#ifndef M_PI
#define M_PI 3.14159265358979323846 /* math.pi (some compilers' math.h has no M_PI) */
#endif

typedef struct {
    double l2, l3, lam5;
    double lo[5], hi[5];
    double coupling, limit_tol, constraint_tol;
    double residual, rot_err;
    int reach;
} State;

#define N_ARGS 28
#define STATE_OFFSET (N_ARGS * sizeof(double))

static PyObject *np_hypot = NULL;  /* numpy.hypot, looked up at the first use */
static double rotation_tol = 0.0;
static long f_stretched, f_column_roll_aligned, f_roll_vertical, f_flange_on_axis, f_theta5_double;
static int configured = 0;

static PyObject *s_l1, *s_l2, *s_l3, *s_lambda5, *s_l6, *s_lambda6, *s_lower, *s_upper, *s_roll_coupling;

/* A Python float, or an int that a double holds exactly (its arithmetic with a float is then
 * the same): 1 and *out set, else 0 (the caller falls back to Python). */
static int exact_number(PyObject *o, double *out, int allow_int)
{
    if (PyFloat_CheckExact(o)) {
        *out = PyFloat_AS_DOUBLE(o);
        return 1;
    }
    if (allow_int && PyLong_CheckExact(o)) {
        int overflow = 0;
        long long v = PyLong_AsLongLongAndOverflow(o, &overflow);
        if (overflow)
            return 0;
        if (v == -1 && PyErr_Occurred()) {
            PyErr_Clear();
            return 0;
        }
        if (v > 9007199254740992LL || v < -9007199254740992LL)
            return 0;
        *out = (double)v;
        return 1;
    }
    return 0;
}

/* getattr(obj, name) as an exact float: 1 ok, 0 fall back, -1 error raised. */
static int attr_float(PyObject *obj, PyObject *name, double *out, int allow_int)
{
    PyObject *v = PyObject_GetAttr(obj, name);
    if (v == NULL)
        return -1;
    int ok = exact_number(v, out, allow_int);
    Py_DECREF(v);
    return ok;
}

/* A tuple of five exact floats: 1 ok, 0 fall back, -1 error raised. */
static int attr_five(PyObject *obj, PyObject *name, double out[5])
{
    PyObject *v = PyObject_GetAttr(obj, name);
    if (v == NULL)
        return -1;
    int ok = PyTuple_CheckExact(v) && PyTuple_GET_SIZE(v) == 5;
    for (Py_ssize_t i = 0; ok && i < 5; i++)
        ok = exact_number(PyTuple_GET_ITEM(v, i), &out[i], 0);
    Py_DECREF(v);
    return ok;
}

/* Python's max(a, b): a unless b > a (so a NaN first stays). */
static inline double py_max(double a, double b) { return b > a ? b : a; }
/* Python's min(a, b): a unless b < a. */
static inline double py_min(double a, double b) { return b < a ? b : a; }

/* −x as a value of its own, which the compiler cannot fold into the operations that use it
 * ((−a)·b into −(a·b), x − (−a)·b into x + a·b): exact for numbers, but not for a NaN's sign
 * bit, which Python (one operation at a time) keeps. */
static inline double neg(double x)
{
    volatile double r = -x;
    return r;
}

static PyObject *fallback(void) { Py_RETURN_NOTIMPLEMENTED; }

static PyObject *prepare(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    (void)self;
    if (nargs != 6) {
        PyErr_SetString(PyExc_TypeError, "prepare() takes 6 arguments");
        return NULL;
    }
    PyObject *Tobj = args[0], *tool = args[1], *limits = args[2], *robot = args[3];
    double m[16];
    {
        Py_buffer view;
        if (PyObject_GetBuffer(Tobj, &view, PyBUF_RECORDS_RO) < 0) {
            PyErr_Clear();
            return fallback();
        }
        int ok = view.ndim == 2 && view.shape[0] == 4 && view.shape[1] == 4 && view.itemsize == 8
                 && view.format != NULL && strcmp(view.format, "d") == 0;
        if (ok) {
            const char *base = (const char *)view.buf;
            for (int i = 0; i < 4; i++)
                for (int j = 0; j < 4; j++)
                    memcpy(&m[4 * i + j], base + i * view.strides[0] + j * view.strides[1], sizeof(double));
        }
        PyBuffer_Release(&view);
        if (!ok)
            return fallback();
    }
    /* T.tolist() */
    const double x0 = m[0], y0 = m[1], a0 = m[2], o0 = m[3];
    const double x1 = m[4], y1 = m[5], a1 = m[6], o1 = m[7];
    const double x2 = m[8], y2 = m[9], a2 = m[10], o2 = m[11];
    const double b0 = m[12], b1 = m[13], b2 = m[14], b3 = m[15];
    /* sum(bottom): the start 0 (an int) + b0 is b0, then float additions (from 3.12 with
     * Neumaier's compensation, as builtin sum does) */
    double bsum;
    {
        double f = 0.0 + b0;
#if PY_VERSION_HEX >= 0x030C0000
        double c = 0.0;
        const double rest[3] = {b1, b2, b3};
        for (int i = 0; i < 3; i++) {
            double x = rest[i];
            double t = f + x;
            if (fabs(f) >= fabs(x))
                c += (f - t) + x;
            else
                c += (x - t) + f;
            f = t;
        }
        if (c != 0.0 && isfinite(c))
            f += c;
#else
        f += b1;
        f += b2;
        f += b3;
#endif
        bsum = f;
    }
    if (!isfinite(x0 + y0 + a0 + o0 + x1 + y1 + a1 + o1 + x2 + y2 + a2 + o2 + bsum))
        Py_RETURN_NONE;

    State st;
    double lam6, l6, l1;
    int r;
    if ((r = attr_float(robot, s_l1, &l1, 0)) <= 0 || (r = attr_float(robot, s_l2, &st.l2, 0)) <= 0
        || (r = attr_float(robot, s_l3, &st.l3, 0)) <= 0 || (r = attr_float(robot, s_lambda5, &st.lam5, 0)) <= 0
        || (r = attr_float(tool, s_l6, &l6, 1)) <= 0 || (r = attr_float(tool, s_lambda6, &lam6, 1)) <= 0
        || (r = attr_five(limits, s_lower, st.lo)) <= 0 || (r = attr_five(limits, s_upper, st.hi)) <= 0
        || (r = attr_float(limits, s_roll_coupling, &st.coupling, 0)) <= 0
        || (r = exact_number(args[4], &st.constraint_tol, 1)) <= 0
        || (r = exact_number(args[5], &st.limit_tol, 1)) <= 0)
        return r < 0 ? NULL : fallback();
    if (st.l2 == 0.0 || !configured)  /* 0.5 / l2 raises ZeroDivisionError in Python */
        return fallback();
    const double l2 = st.l2, l3 = st.l3;

    const double k = st.lam5 + lam6;
    double wx = o0 - k * a0, wy = o1 - k * a1, wz = o2 - k * a2;
    if (l6 != 0.0) {
        wx = wx - l6 * x0;
        wy = wy - l6 * x1;
        wz = wz - l6 * x2;
    }
    const double h = l1 - wz;
    double rho2 = wx * wx + wy * wy;
    double rho = sqrt(rho2);
    double c1, s1;
    if (rho < 1e-12) {  /* Θ'1 from the roll axis (or 0 if it is vertical too) */
        if (np_hypot == NULL) {
            PyObject *np = PyImport_ImportModule("numpy");
            if (np == NULL)
                return NULL;
            np_hypot = PyObject_GetAttrString(np, "hypot");
            Py_DECREF(np);
            if (np_hypot == NULL)
                return NULL;
        }
        PyObject *hv = PyObject_CallFunction(np_hypot, "dd", a0, a1);
        if (hv == NULL)
            return NULL;
        double ah = PyFloat_AsDouble(hv);
        Py_DECREF(hv);
        if (ah == -1.0 && PyErr_Occurred())
            return NULL;
        if (ah > 1e-12) {
            c1 = a0 / ah;
            s1 = a1 / ah;
        } else {
            c1 = 1.0;
            s1 = 0.0;
        }
        rho = 0.0;
        rho2 = rho * rho;
    } else {
        double inv = 1.0 / rho;
        c1 = wx * inv;
        s1 = wy * inv;
    }
    const double d2 = rho2 + h * h;
    const double inv_d = 1.0 / py_max(sqrt(d2), 1e-300);
    double cos_al = (d2 + (l2 * l2 - l3 * l3)) * (inv_d * (0.5 / l2));
    st.reach = fabs(cos_al) <= 1.0 + 1e-12;
    cos_al = py_min(1.0, py_max(-1.0, cos_al));
    const double sin_al = sqrt(1.0 - cos_al * cos_al);
    const double nsin_al = neg(sin_al);
    const double u = c1 * a0 + s1 * a1;
    const double inv_n = 1.0 / py_max(sqrt(u * u + a2 * a2), 1e-300);
    const double cphi = rho * inv_d, sphi = h * inv_d;
    const double c2a = cphi * cos_al + sphi * sin_al, s2a = sphi * cos_al - cphi * sin_al;
    const double c2b = cphi * cos_al + sphi * nsin_al, s2b = sphi * cos_al - cphi * nsin_al;
    const double fc1 = neg(c1), fs1 = neg(s1), frho = neg(rho);
    const double fu = fc1 * a0 + fs1 * a1;
    const double finv_n = 1.0 / py_max(sqrt(fu * fu + a2 * a2), 1e-300);
    const double fcphi = frho * inv_d;
    const double fc2a = fcphi * cos_al + sphi * sin_al, fs2a = sphi * cos_al - fcphi * sin_al;
    const double fc2b = fcphi * cos_al + sphi * nsin_al, fs2b = sphi * cos_al - fcphi * nsin_al;
    const double yx[N_ARGS] = {
        s1, -a2, c1 * x1 - s1 * x0, s2a, h - l2 * s2a, s2b, h - l2 * s2b,
        fs1, -a2, fc1 * x1 - fs1 * x0, fs2a, h - l2 * fs2a, fs2b, h - l2 * fs2b,
        c1, u, (a2 * (c1 * x0 + s1 * x1) - u * x2) * inv_n, c2a, rho - l2 * c2a, c2b, rho - l2 * c2b,
        fc1, fu, (a2 * (fc1 * x0 + fs1 * x1) - fu * x2) * finv_n, fc2a, frho - l2 * fc2a, fc2b, frho - l2 * fc2b,
    };
    st.residual = o0 * a1 - o1 * a0 + l6 * y2;
    /* rotation_error(T): Python's max of the ten, the first kept unless a later one is greater */
    const double cx = a1 * x2 - a2 * x1, cy = a2 * x0 - a0 * x2, cz = a0 * x1 - a1 * x0;
    const double errs[10] = {
        fabs(x0 * x0 + x1 * x1 + x2 * x2 - 1.0), fabs(a0 * a0 + a1 * a1 + a2 * a2 - 1.0),
        fabs(x0 * a0 + x1 * a1 + x2 * a2), fabs(y0 - cx), fabs(y1 - cy), fabs(y2 - cz),
        fabs(b0), fabs(b1), fabs(b2), fabs(b3 - 1.0),
    };
    double rot_err = errs[0];
    for (int i = 1; i < 10; i++)
        rot_err = py_max(rot_err, errs[i]);
    st.rot_err = rot_err;

    PyObject *out = PyBytes_FromStringAndSize(NULL, (Py_ssize_t)(STATE_OFFSET + sizeof(State)));
    if (out == NULL)
        return NULL;
    char *p = PyBytes_AS_STRING(out);
    memcpy(p, yx, sizeof(yx));
    memcpy(p + STATE_OFFSET, &st, sizeof(State));
    return out;
}

static PyObject *finish(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    (void)self;
    if (nargs != 2 || !PyBytes_CheckExact(args[1])
        || PyBytes_GET_SIZE(args[1]) != (Py_ssize_t)(STATE_OFFSET + sizeof(State))) {
        PyErr_SetString(PyExc_TypeError, "finish(angles, state): state must be prepare()'s bytes");
        return NULL;
    }
    State st;
    memcpy(&st, PyBytes_AS_STRING(args[1]) + STATE_OFFSET, sizeof(State));
    double ang[14];
    {
        Py_buffer view;
        if (PyObject_GetBuffer(args[0], &view, PyBUF_RECORDS_RO) < 0)
            return NULL;
        int ok = view.ndim == 1 && view.shape[0] == 14 && view.itemsize == 8 && view.format != NULL
                 && strcmp(view.format, "d") == 0;
        if (ok)
            for (int i = 0; i < 14; i++)
                memcpy(&ang[i], (const char *)view.buf + i * view.strides[0], sizeof(double));
        PyBuffer_Release(&view);
        if (!ok) {
            PyErr_SetString(PyExc_TypeError, "finish(angles, state): angles must be float64 (14,)");
            return NULL;
        }
    }
    const double limit_tol = st.limit_tol, coupling = st.coupling;
    const double lo5 = st.lo[4], hi5 = st.hi[4];
    const double lo_t0 = st.lo[0] - limit_tol, lo_t1 = st.lo[1] - limit_tol, lo_t2 = st.lo[2] - limit_tol,
                 lo_t3 = st.lo[3] - limit_tol, lo_t5 = lo5 - limit_tol;
    const double hi_t0 = st.hi[0] + limit_tol, hi_t1 = st.hi[1] + limit_tol, hi_t2 = st.hi[2] + limit_tol,
                 hi_t3 = st.hi[3] + limit_tol, hi_t5 = hi5 + limit_tol;
    const double two_pi = 2.0 * M_PI, pi = M_PI;
    double sols[45];
    unsigned char ok[8];
    double lower5 = lo5;
    for (int half = 0; half < 2; half++) {
        const double *a = ang + 7 * half;
        const double th1 = a[0], th4 = a[1], th2 = a[3], th3 = a[4], th2b = a[5], th3b = a[6];
        double th5 = a[2];
        double shift5 = 0.0;
        if (coupling != 0.0) {  /* Θ'5's window moves with Θ'4: its lower edge lo5 − c·Θ'4 */
            shift5 = coupling * th4;
            lower5 = lo5 - shift5;
            if (th5 < lower5)
                th5 = th5 + two_pi;
            else if (th5 >= lower5 + two_pi)
                th5 = th5 - two_pi;
        } else if (lower5 > -pi && th5 < lower5) {
            th5 = th5 + two_pi;
        } else if (lower5 + two_pi <= pi && th5 >= lower5 + two_pi) {
            th5 = th5 - two_pi;
        }
        const double alt5 = th5 < lower5 + pi ? th5 + two_pi : th5 - two_pi;
        double t5a, t5b;
        if (th5 <= alt5) {
            t5a = th5;
            t5b = alt5;
        } else {
            t5a = alt5;
            t5b = th5;
        }
        const int ok14 = st.reach && lo_t0 <= th1 && th1 <= hi_t0 && lo_t3 <= th4 && th4 <= hi_t3;
        const double va = t5a + shift5, vb = t5b + shift5;
        const int ok5a = lo_t5 <= va && va <= hi_t5, ok5b = lo_t5 <= vb && vb <= hi_t5;
        const int ok1 = ok14 && lo_t1 <= th2 && th2 <= hi_t1 && lo_t2 <= th3 && th3 <= hi_t2;
        const int ok2 = ok14 && lo_t1 <= th2b && th2b <= hi_t1 && lo_t2 <= th3b && th3b <= hi_t2;
        const double row[20] = {th1, th2, th3, th4, t5a, th1, th2, th3, th4, t5b,
                                th1, th2b, th3b, th4, t5a, th1, th2b, th3b, th4, t5b};
        memcpy(sols + 20 * half, row, sizeof(row));
        ok[4 * half] = (unsigned char)(ok1 && ok5a);
        ok[4 * half + 1] = (unsigned char)(ok1 && ok5b);
        ok[4 * half + 2] = (unsigned char)(ok2 && ok5a);
        ok[4 * half + 3] = (unsigned char)(ok2 && ok5b);
    }
    if (!(st.rot_err <= rotation_tol))  /* not a rigid transform: no solution is valid */
        memset(ok, 0, sizeof(ok));
    int pick = 0, any_ok = 0;
    for (int i = 0; i < 8; i++)
        if (ok[i]) {
            pick = i;
            any_ok = 1;
            break;
        }
    memcpy(sols + 40, sols + 5 * pick, 5 * sizeof(double));
    /* singular_states(theta) */
    const double tol = 1e-6;
    const double t1 = sols[41], t2 = sols[42], t3 = sols[43], t4 = sols[44];
    const double c3 = cos(t3);
    const double r = st.l2 * cos(t1) + st.l3 * cos(t2) + st.lam5 * c3;
    const int on_axis = fabs(r) < tol, roll_vertical = fabs(c3) < tol;
    double lo4 = lo5, hi4 = hi5;
    if (coupling != 0.0) {
        lo4 = lo5 - coupling * t3;
        hi4 = hi5 - coupling * t3;
    }
    const int dbl = (t4 + two_pi <= hi4 + tol && fabs(t4 - lo4) <= tol)
                    || (t4 - two_pi >= lo4 - tol && fabs(t4 - hi4) <= tol);
    const long flags = (fabs(sin(t2 - t1)) < tol ? f_stretched : 0)
                       | (roll_vertical && on_axis ? f_column_roll_aligned : 0)
                       | (roll_vertical ? f_roll_vertical : 0)
                       | (on_axis ? f_flange_on_axis : 0)
                       | (dbl ? f_theta5_double : 0);
    const int valid = any_ok && fabs(st.residual) <= st.constraint_tol;
    /* one buffer: the 45 floats, then the 8 flags (three array views of it in Python) */
    PyObject *buf = PyByteArray_FromStringAndSize(NULL, (Py_ssize_t)(sizeof(sols) + sizeof(ok)));
    if (buf == NULL)
        return NULL;
    memcpy(PyByteArray_AS_STRING(buf), sols, sizeof(sols));
    memcpy(PyByteArray_AS_STRING(buf) + sizeof(sols), ok, sizeof(ok));
    return Py_BuildValue("(NNdNld)", buf, PyBool_FromLong(valid), st.residual, PyBool_FromLong(st.reach), flags,
                         st.rot_err);
}

/* ---------------------------------------------------------------- the batched working branch
 * The arithmetic of kinematics.inverse.inverse_kinematics_batch's work() for one chunk, in two
 * passes around numpy's arctan2 (which Python calls on the whole chunk in between), with the
 * GIL released. Each numpy operation is one C operation here, element by element in the same
 * order: np.maximum and np.clip keep a NaN operand (numpy propagates it), np.where is a
 * conditional, np.sum over three is left to right, as numpy sums (tests check it). */

/* A buffer of float64 (or bool, fmt "?") with the given number of dimensions: 1 ok, 0 error set. */
static int get_view(PyObject *obj, Py_buffer *view, int writable, int ndim, const char *fmt, const char *what)
{
    if (PyObject_GetBuffer(obj, view, writable ? PyBUF_RECORDS : PyBUF_RECORDS_RO) < 0)
        return 0;
    if (view->ndim != ndim || view->format == NULL || strcmp(view->format, fmt) != 0
        || view->itemsize != (fmt[0] == '?' ? 1 : 8)) {
        PyBuffer_Release(view);
        PyErr_Format(PyExc_TypeError, "%s: wrong dtype or number of dimensions", what);
        return 0;
    }
    return 1;
}

/* np.maximum(v, b) for a number b: v if it is NaN (numpy propagates it) */
static inline double np_max(double v, double b) { return isnan(v) ? v : (v > b ? v : b); }

/* np.clip(v, -1, 1): a NaN stays as it is */
static inline double np_clip1(double v)
{
    if (isnan(v))
        return v;
    return v < -1.0 ? -1.0 : (v > 1.0 ? 1.0 : v);
}

/* batch_prepare(blk, S, valid, l1, k, l6, use_l6, lsq, half_inv_l2, l2, constraint_tol) -> bool
 *     blk: poses, float64 (m, 4, 4) (any strides); S: float64 (10, m), C-contiguous, filled
 *     with the atan2 arguments y (rows 0-4: Θ'1, Θ'2, Θ'3, Θ'4, Θ'5) and x (rows 5-9); valid:
 *     bool (m,), contiguous, set to reach & |residual| <= constraint_tol & rigid. lsq is
 *     l2² − l3², half_inv_l2 0.5 / l2 [1/m] (Python's floats); lengths [m]. False (S and
 *     valid partly written): a wrist centre is on the column axis (ρ < 1e-12), where numpy
 *     computes the whole chunk differently (Θ'1 from the roll axis): run it in numpy. */
static PyObject *batch_prepare(PyObject *self, PyObject *args)
{
    (void)self;
    PyObject *blk_o, *S_o, *valid_o;
    double l1, k, l6, lsq, qinv, l2, ctol;
    int use_l6;
    if (!PyArg_ParseTuple(args, "OOOdddidddd", &blk_o, &S_o, &valid_o, &l1, &k, &l6, &use_l6, &lsq, &qinv, &l2,
                          &ctol))
        return NULL;
    if (!configured) {
        PyErr_SetString(PyExc_RuntimeError, "batch_prepare: configure() first");
        return NULL;
    }
    Py_buffer B, S, V;
    if (!get_view(blk_o, &B, 0, 3, "d", "batch_prepare(blk)"))
        return NULL;
    if (!get_view(S_o, &S, 1, 2, "d", "batch_prepare(S)")) {
        PyBuffer_Release(&B);
        return NULL;
    }
    if (!get_view(valid_o, &V, 1, 1, "?", "batch_prepare(valid)")) {
        PyBuffer_Release(&B);
        PyBuffer_Release(&S);
        return NULL;
    }
    const Py_ssize_t m = B.shape[0];
    if (B.shape[1] != 4 || B.shape[2] != 4 || S.shape[0] != 10 || S.shape[1] != m || S.strides[1] != 8
        || S.strides[0] != 8 * m || V.shape[0] != m || V.strides[0] != 1) {
        PyBuffer_Release(&B);
        PyBuffer_Release(&S);
        PyBuffer_Release(&V);
        PyErr_SetString(PyExc_ValueError, "batch_prepare: blk (m, 4, 4), S (10, m) C-contiguous, valid (m,)");
        return NULL;
    }
    const char *base = (const char *)B.buf;
    const Py_ssize_t t0 = B.strides[0], t1 = B.strides[1], t2 = B.strides[2];
    double *Y0 = (double *)S.buf, *Y1 = Y0 + m, *Y2 = Y1 + m, *Y3 = Y2 + m, *Y4 = Y3 + m;
    double *X0 = Y4 + m, *X1 = X0 + m, *X2 = X1 + m, *X3 = X2 + m, *X4 = X3 + m;
    char *ok = (char *)V.buf;
    const double tol = rotation_tol;
    int off_axis = 1;
    Py_BEGIN_ALLOW_THREADS
    for (Py_ssize_t i = 0; i < m; i++) {
        const char *p = base + i * t0;
#define E(r, c) (*(const double *)(p + (r) * t1 + (c) * t2))
        const double x0 = E(0, 0), y0 = E(0, 1), a0 = E(0, 2), o0 = E(0, 3);
        const double x1 = E(1, 0), y1 = E(1, 1), a1 = E(1, 2), o1 = E(1, 3);
        const double x2 = E(2, 0), y2 = E(2, 1), a2 = E(2, 2), o2 = E(2, 3);
        const double b0 = E(3, 0), b1 = E(3, 1), b2 = E(3, 2), b3 = E(3, 3);
#undef E
        /* _wrist */
        double wx = o0 - k * a0, wy = o1 - k * a1, wz = o2 - k * a2;
        if (use_l6) {
            wx = wx - l6 * x0;
            wy = wy - l6 * x1;
            wz = wz - l6 * x2;
        }
        /* _azimuth (no pose of the chunk on the column axis) */
        const double rho2 = wx * wx + wy * wy;
        const double rho = sqrt(rho2);
        if (rho < 1e-12) {
            off_axis = 0;
            break;
        }
        const double inv = 1.0 / rho;
        const double c1 = wx * inv, s1 = wy * inv;
        /* _arm, the working elbow */
        const double h = l1 - wz;
        const double d2 = rho2 + h * h;
        const double inv_d = 1.0 / np_max(sqrt(d2), 1e-300);
        double cos_al = (d2 + lsq) * (inv_d * qinv);
        const int reach = fabs(cos_al) <= 1.0 + 1e-12;
        cos_al = np_clip1(cos_al);
        const double sin_al = sqrt(1.0 - cos_al * cos_al);
        const double cphi = rho * inv_d, sphi = h * inv_d;
        const double c2 = cphi * cos_al + sphi * sin_al;
        const double s2 = sphi * cos_al - cphi * sin_al;
        /* _wrist_angles */
        const double u = c1 * a0 + s1 * a1;
        const double inv_n = 1.0 / np_max(sqrt(u * u + a2 * a2), 1e-300);
        const double s5 = c1 * x1 - s1 * x0;
        const double c5 = (a2 * (c1 * x0 + s1 * x1) - u * x2) * inv_n;
        Y0[i] = s1;
        X0[i] = c1;
        Y1[i] = s2;
        X1[i] = c2;
        Y2[i] = h - l2 * s2;
        X2[i] = rho - l2 * c2;
        Y3[i] = -a2;
        X3[i] = u;
        Y4[i] = s5;
        X4[i] = c5;
        /* the residual and rotation_error(blk) <= ROTATION_TOL (a NaN term fails it) */
        const double res = o0 * a1 - o1 * a0 + l6 * y2;
        const double cx = a1 * x2 - a2 * x1, cy = a2 * x0 - a0 * x2, cz = a0 * x1 - a1 * x0;
        const int rigid = fabs(x0 * x0 + x1 * x1 + x2 * x2 - 1.0) <= tol && fabs(a0 * a0 + a1 * a1 + a2 * a2 - 1.0) <= tol
                          && fabs(x0 * a0 + x1 * a1 + x2 * a2) <= tol && fabs(y0 - cx) <= tol
                          && fabs(y1 - cy) <= tol && fabs(y2 - cz) <= tol && fabs(b0) <= tol && fabs(b1) <= tol
                          && fabs(b2) <= tol && fabs(b3 - 1.0) <= tol;
        ok[i] = (char)(reach && fabs(res) <= ctol && rigid);
    }
    Py_END_ALLOW_THREADS
    PyBuffer_Release(&B);
    PyBuffer_Release(&S);
    PyBuffer_Release(&V);
    return PyBool_FromLong(off_axis);
}

/* batch_finish(A, dst, valid, lower5, two_pi, upper_wrap, wrap_lo, wrap_hi, coupling, mid, half, n_tested)
 *     A: float64 (≥ 5 rows, m), C-contiguous: arctan2 of batch_prepare's arguments [rad];
 *     dst: float64 (m, 5), C-contiguous: Θ' [rad]; valid: bool (m,), batch_prepare's, and-ed
 *     with the limit tests. Θ'5 wrapped as _wrist_angles does: coupling c != 0, into
 *     [lower5 − c·Θ'4, + two_pi); else by wrap_lo (Θ'5 < lower5: + two_pi) and wrap_hi
 *     (Θ'5 >= upper_wrap = lower5 + two_pi: − two_pi). mid, half: five floats [rad] (mid 0:
 *     no subtraction); the first n_tested joints are tested |Θ'j − mid_j| <= half_j
 *     (Θ'5 + c·Θ'4 for the fifth). */
static PyObject *batch_finish(PyObject *self, PyObject *args)
{
    (void)self;
    PyObject *A_o, *dst_o, *valid_o;
    double lower5, two_pi, upper_wrap, coupling, mid[5], half[5];
    int wrap_lo, wrap_hi, n_tested;
    if (!PyArg_ParseTuple(args, "OOOdddiid(ddddd)(ddddd)i", &A_o, &dst_o, &valid_o, &lower5, &two_pi, &upper_wrap,
                          &wrap_lo, &wrap_hi, &coupling, &mid[0], &mid[1], &mid[2], &mid[3], &mid[4], &half[0],
                          &half[1], &half[2], &half[3], &half[4], &n_tested))
        return NULL;
    if (n_tested < 0 || n_tested > 5) {
        PyErr_SetString(PyExc_ValueError, "batch_finish: n_tested in 0..5");
        return NULL;
    }
    Py_buffer A, D, V;
    if (!get_view(A_o, &A, 0, 2, "d", "batch_finish(A)"))
        return NULL;
    if (!get_view(dst_o, &D, 1, 2, "d", "batch_finish(dst)")) {
        PyBuffer_Release(&A);
        return NULL;
    }
    if (!get_view(valid_o, &V, 1, 1, "?", "batch_finish(valid)")) {
        PyBuffer_Release(&A);
        PyBuffer_Release(&D);
        return NULL;
    }
    const Py_ssize_t m = V.shape[0];
    if (A.shape[0] < 5 || A.shape[1] != m || A.strides[1] != 8 || A.strides[0] != 8 * m || D.shape[0] != m
        || D.shape[1] != 5 || D.strides[1] != 8 || D.strides[0] != 40 || V.strides[0] != 1) {
        PyBuffer_Release(&A);
        PyBuffer_Release(&D);
        PyBuffer_Release(&V);
        PyErr_SetString(PyExc_ValueError, "batch_finish: A (>= 5, m), dst (m, 5) C-contiguous, valid (m,)");
        return NULL;
    }
    const double *A0 = (const double *)A.buf, *A1 = A0 + m, *A2 = A1 + m, *A3 = A2 + m, *A4 = A3 + m;
    double *dst = (double *)D.buf;
    char *ok = (char *)V.buf;
    const int coupled = coupling != 0.0;
    Py_BEGIN_ALLOW_THREADS
    for (Py_ssize_t i = 0; i < m; i++) {
        double th[5] = {A0[i], A1[i], A2[i], A3[i], A4[i]};
        double th5 = th[4];
        if (coupled) {
            const double edge = lower5 - coupling * th[3];
            th5 = th5 < edge ? th5 + two_pi : th5;
            th5 = th5 >= edge + two_pi ? th5 - two_pi : th5;
        } else {
            if (wrap_lo)
                th5 = th5 < lower5 ? th5 + two_pi : th5;
            if (wrap_hi)
                th5 = th5 >= upper_wrap ? th5 - two_pi : th5;
        }
        th[4] = th5;
        int good = ok[i] != 0;
        for (int j = 0; j < n_tested; j++) {
            const double tj = (j == 4 && coupled) ? th[4] + coupling * th[3] : th[j];
            const double v = mid[j] != 0.0 ? tj - mid[j] : tj;
            good = good && fabs(v) <= half[j];
        }
        memcpy(dst + 5 * i, th, sizeof(th));
        ok[i] = (char)good;
    }
    Py_END_ALLOW_THREADS
    PyBuffer_Release(&A);
    PyBuffer_Release(&D);
    PyBuffer_Release(&V);
    Py_RETURN_NONE;
}

static PyObject *configure(PyObject *self, PyObject *args)
{
    (void)self;
    if (!PyArg_ParseTuple(args, "dlllll", &rotation_tol, &f_stretched, &f_column_roll_aligned, &f_roll_vertical,
                          &f_flange_on_axis, &f_theta5_double))
        return NULL;
    configured = 1;
    Py_RETURN_NONE;
}

static PyMethodDef methods[] = {
    {"prepare", (PyCFunction)(void (*)(void))prepare, METH_FASTCALL,
     "prepare(T, tool, limits, robot, constraint_tol, limit_tol): the 28 atan2 arguments and the state "
     "(bytes), None (an entry not finite) or NotImplemented (use the Python path)."},
    {"finish", (PyCFunction)(void (*)(void))finish, METH_FASTCALL,
     "finish(angles, state): (buffer of solutions [rad] and flags, valid, residual [m], reachable, states, rotation error)."},
    {"batch_prepare", batch_prepare, METH_VARARGS,
     "batch_prepare(blk, S, valid, l1, k, l6, use_l6, lsq, half_inv_l2, l2, constraint_tol): a chunk's atan2 "
     "arguments into S (10, m) and reach & residual & rigidity into valid; False: a wrist on the column axis."},
    {"batch_finish", batch_finish, METH_VARARGS,
     "batch_finish(A, dst, valid, lower5, two_pi, upper_wrap, wrap_lo, wrap_hi, coupling, mid, half, n_tested): "
     "Θ'5 wrapped, Θ' [rad] into dst (m, 5), the limit tests and-ed into valid."},
    {"configure", configure, METH_VARARGS, "configure(rotation_tol, five flag values): the module constants."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_ik1", "One pose's closed-form inverse kinematics, all branches (C).", -1, methods,
    NULL, NULL, NULL, NULL,
};

PyMODINIT_FUNC PyInit__ik1(void)
{
#define INTERN(var, text) if ((var = PyUnicode_InternFromString(text)) == NULL) return NULL
    INTERN(s_l1, "l1");
    INTERN(s_l2, "l2");
    INTERN(s_l3, "l3");
    INTERN(s_lambda5, "lambda5");
    INTERN(s_l6, "l6");
    INTERN(s_lambda6, "lambda6");
    INTERN(s_lower, "lower");
    INTERN(s_upper, "upper");
    INTERN(s_roll_coupling, "roll_coupling");
#undef INTERN
    return PyModule_Create(&module);
}
