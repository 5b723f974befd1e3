/* irb6_plan._ik1: the closed-form inverse kinematics of kinematics/inverse.py in C, one branch
 * of one pose at a time (branch() below), for the two entries that use it:
 *
 * solve(T, tool, limits, robot, constraint_tol, limit_tol) -> IKResult | None
 *     inverse_kinematics of one pose, all eight branches, as the finished record: T float64
 *     (4, 4), any strides. None: an entry of T is not finite (the numpy path then raises its
 *     error). The record's arrays are views of one buffer made here (solutions (8, 5) and
 *     theta (5,) [rad], states a 0-d int64, solutions_valid (8,) bool), its 0-d results numpy
 *     scalars (valid, reachable np.bool_; residual_m, rotation_error np.float64), the other
 *     fields the arguments; it is made as the dataclass's own __init__ makes it (object.__new__,
 *     then object.__setattr__ of each field), without its Python frame.
 * many_prepare(T, S, ...), many_finish(A, ...)
 *     inverse_kinematics of a batch of finite poses, all eight branches, the GIL released: the
 *     same branch_args, wrap5 and record entries as solve(), around numpy's arctan2 of the whole
 *     batch, into the record's arrays (made by the caller).
 * batch_prepare(blk, S, valid, ...), batch_finish(A, dst, valid, ...)
 *     inverse_kinematics_batch's working branch for a chunk of poses, the GIL released: the
 *     same branch_args and wrap5 as solve(), around numpy's arctan2 of the whole chunk (its
 *     SIMD loop: two to four times libm's atan2 one value at a time), which Python calls.
 * configure(rotation_tol, stretched, column_roll_aligned, roll_vertical, flange_on_axis,
 *     theta5_double, result_type, field_names, ndarray, float64, bool_, int64): the module
 *     constants and the types solve() builds with (set once at import; field_names must be
 *     result_type's fields, in any order, and the record's fields are exactly FIELDS below).
 *
 * The formulas, the order of the checks and the thresholds are those of the numpy code
 * (_wrist, _azimuth, _arm, _wrist_angles, inverse_kinematics_array, singular_states); sqrt,
 * cos and sin are libm's, atan2 libm's for one pose and numpy's for a chunk. Results agree with numpy's within docs/performance.md's rule
 * ("What is exact and what agrees"), not to the bit. */

#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <stdint.h>
#include <string.h>

#ifndef M_PI
#define M_PI 3.14159265358979323846 /* math.pi (some compilers' math.h has no M_PI) */
#endif
#define TWO_PI (2.0 * M_PI)

static double rotation_tol = 0.0;
static long f_stretched, f_column_roll_aligned, f_roll_vertical, f_flange_on_axis, f_theta5_double;
static int configured = 0;

static PyObject *s_l1, *s_l2, *s_l3, *s_lambda5, *s_l6, *s_lambda6, *s_lower, *s_upper, *s_roll_coupling;

/* What solve() builds its record with (configure): the record's type, numpy's ndarray type,
 * the scalar types float64 and int64 (called on a Python number), np.True_ and np.False_, the
 * dtypes of the buffer's views and their shapes and byte offsets. */
static PyObject *result_type, *ndarray_type, *float64_type, *np_true, *np_false;
static PyObject *dt_f8, *dt_bool, *dt_i8, *shape_sols, *shape_theta, *shape_ok, *shape_0d;
static PyObject *off_sols, *off_theta, *off_states, *off_ok;

/* The record's fields, in the order solve() fills them (field_names must hold exactly these). */
enum { F_THETA, F_VALID, F_RESIDUAL, F_REACHABLE, F_SOLUTIONS, F_SOLUTIONS_VALID, F_STATES, F_LIMITS, F_POSE,
       F_TOOL, F_CONSTRAINT_TOL, F_ROTATION_ERROR, F_ROBOT, F_LIMIT_TOL, N_FIELDS };
static const char *const FIELDS[N_FIELDS] = {"theta", "valid", "residual_m", "reachable", "solutions",
                                             "solutions_valid", "states", "limits", "pose", "tool",
                                             "constraint_tol", "rotation_error", "robot", "limit_tol"};
static PyObject *field_name[N_FIELDS];

/* The buffer of one record: 40 + 5 float64 (solutions, theta) [rad], one int64 (states), 8 bools. */
#define OFF_THETA (40 * 8)
#define OFF_STATES (45 * 8)
#define OFF_OK (46 * 8)
#define BUF_BYTES (OFF_OK + 8)

/* The robot's and the tool's numbers a branch needs: lengths [m], Θ'5's lower edge [rad] and
 * the roll coupling c (0: the window does not move with Θ'4). */
typedef struct {
    double l1, l2, l3, k, l6, lower5, coupling;
} Geometry;

/* One pose's entries: x, y, a (the rotation's columns), o (the tool point), the bottom row. */
typedef struct {
    double x[3], y[3], a[3], o[3], b[4];
} Pose;

/* np.maximum(v, b) / np.minimum: a NaN propagates. */
static inline double np_max(double v, double b) { return (isnan(v) || v > b) ? v : b; }
static inline double np_min(double v, double b) { return (isnan(v) || v < b) ? v : b; }

/* np.clip(v, -1, 1): a NaN stays as it is. */
static inline double np_clip1(double v)
{
    if (isnan(v))
        return v;
    return v < -1.0 ? -1.0 : (v > 1.0 ? 1.0 : v);
}

/* The parts of inverse.py's _branch that the branches share: the wrist centre's azimuth
 * (c1, s1) and distance ρ from the column axis (_wrist, _azimuth; on the column axis Θ'1 comes
 * from the roll axis, or is 0 if it is vertical too), and the arm triangle's h, 1/d, cos α and
 * sin α (_arm, the working elbow; the other negates sin α). */
typedef struct {
    double c1, s1, rho, rho2, h, inv_d, cos_al, sin_al;
    int reach;
} Shared;

static void shared_args(const Pose *p, const Geometry *g, Shared *sh)
{
    const double *x = p->x, *a = p->a, *o = p->o;
    double wx = o[0] - g->k * a[0], wy = o[1] - g->k * a[1], wz = o[2] - g->k * a[2];
    if (g->l6 != 0.0) {
        wx = wx - g->l6 * x[0];
        wy = wy - g->l6 * x[1];
        wz = wz - g->l6 * x[2];
    }
    sh->rho2 = wx * wx + wy * wy;
    sh->rho = sqrt(sh->rho2);
    if (sh->rho < 1e-12) {
        const double ah = hypot(a[0], a[1]);
        sh->c1 = ah > 1e-12 ? a[0] / ah : 1.0;
        sh->s1 = ah > 1e-12 ? a[1] / ah : 0.0;
        sh->rho = 0.0;
        sh->rho2 = 0.0;
    } else {
        const double inv = 1.0 / sh->rho;
        sh->c1 = wx * inv;
        sh->s1 = wy * inv;
    }
    sh->h = g->l1 - wz;
    const double d2 = sh->rho2 + sh->h * sh->h;
    sh->inv_d = 1.0 / np_max(sqrt(d2), 1e-300);
    double cos_al = (d2 + (g->l2 * g->l2 - g->l3 * g->l3)) * (sh->inv_d * (0.5 / g->l2));
    sh->reach = fabs(cos_al) <= 1.0 + 1e-12;
    sh->cos_al = np_clip1(cos_al);
    sh->sin_al = sqrt(1.0 - sh->cos_al * sh->cos_al);
}

/* One closed-form branch from the shared parts (inverse.py's _branch) up to its five atan2:
 * the arguments (y[j], x[j]) of Θ'1..Θ'5 [rad]; returns whether the wrist centre is within
 * reach. flip: Θ'1 = azimuth + π; elbow +1 the working elbow, −1 the other. */
static int branch_from(const Pose *p, const Geometry *g, const Shared *sh, int flip, int elbow, double y[5],
                       double x5[5])
{
    const double *x = p->x, *a = p->a;
    const double c1 = flip ? -sh->c1 : sh->c1, s1 = flip ? -sh->s1 : sh->s1, rho = flip ? -sh->rho : sh->rho;
    const double sin_al = elbow < 0 ? -sh->sin_al : sh->sin_al, cos_al = sh->cos_al, h = sh->h;
    const double cphi = rho * sh->inv_d, sphi = h * sh->inv_d;
    const double c2 = cphi * cos_al + sphi * sin_al, s2 = sphi * cos_al - cphi * sin_al;
    /* _wrist_angles */
    const double u = c1 * a[0] + s1 * a[1];
    const double inv_n = 1.0 / np_max(sqrt(u * u + a[2] * a[2]), 1e-300);
    y[0] = s1;
    x5[0] = c1;
    y[1] = s2;
    x5[1] = c2;
    y[2] = h - g->l2 * s2;
    x5[2] = rho - g->l2 * c2;
    y[3] = -a[2];
    x5[3] = u;
    y[4] = c1 * x[1] - s1 * x[0];
    x5[4] = (a[2] * (c1 * x[0] + s1 * x[1]) - u * x[2]) * inv_n;
    return sh->reach;
}

/* One closed-form branch of one pose (inverse.py's _branch) up to its five atan2. */
static int branch_args(const Pose *p, const Geometry *g, int flip, int elbow, double y[5], double x5[5])
{
    Shared sh;
    shared_args(p, g, &sh);
    return branch_from(p, g, &sh, flip, elbow, y, x5);
}

/* Θ'5 = atan2(...) in (−π, π] [rad] wrapped into its window [lower5 − c·Θ'4, + 2π) (_wrist_angles). */
static double wrap5(double th5, double th4, const Geometry *g)
{
    if (g->coupling != 0.0) {
        const double edge = g->lower5 - g->coupling * th4;
        th5 = th5 < edge ? th5 + TWO_PI : th5;
        return th5 >= edge + TWO_PI ? th5 - TWO_PI : th5;
    }
    if (g->lower5 > -M_PI && th5 < g->lower5)
        th5 = th5 + TWO_PI;
    if (g->lower5 + TWO_PI <= M_PI && th5 >= g->lower5 + TWO_PI)
        th5 = th5 - TWO_PI;
    return th5;
}

/* One closed-form branch of one pose (inverse.py's _branch): Θ'1..Θ'5 [rad] into th, libm's
 * atan2; returns whether the wrist centre is within reach. */
static int branch(const Pose *p, const Geometry *g, int flip, int elbow, double th[5])
{
    double y[5], x[5];
    const int reach = branch_args(p, g, flip, elbow, y, x);
    for (int j = 0; j < 5; j++)
        th[j] = atan2(y[j], x[j]);
    th[4] = wrap5(th[4], th[3], g);
    return reach;
}

/* The constraint residual [m] (constraint.constraint_residual). */
static inline double residual_of(const Pose *p, double l6) { return p->o[0] * p->a[1] - p->o[1] * p->a[0] + l6 * p->y[2]; }

/* constraint.rotation_error: the largest of its ten terms, a NaN propagating (np.maximum). */
static double rotation_error(const Pose *p)
{
    const double *x = p->x, *y = p->y, *z = p->a, *b = p->b;
    const double cx = z[1] * x[2] - z[2] * x[1], cy = z[2] * x[0] - z[0] * x[2], cz = z[0] * x[1] - z[1] * x[0];
    double err = fabs(x[0] * x[0] + x[1] * x[1] + x[2] * x[2] - 1.0);
    const double terms[9] = {z[0] * z[0] + z[1] * z[1] + z[2] * z[2] - 1.0, x[0] * z[0] + x[1] * z[1] + x[2] * z[2],
                             y[0] - cx, y[1] - cy, y[2] - cz, b[0], b[1], b[2], b[3] - 1.0};
    for (int i = 0; i < 9; i++)
        err = np_max(err, fabs(terms[i]));
    return err;
}

/* Reads one pose from a float64 buffer at base with strides s0 (rows), s1 (columns). */
static void read_pose(const char *base, Py_ssize_t s0, Py_ssize_t s1, Pose *p)
{
#define E(r, c) (*(const double *)(base + (r) * s0 + (c) * s1))
    for (int r = 0; r < 3; r++) {
        p->x[r] = E(r, 0);
        p->y[r] = E(r, 1);
        p->a[r] = E(r, 2);
        p->o[r] = E(r, 3);
    }
    for (int c = 0; c < 4; c++)
        p->b[c] = E(3, c);
#undef E
}

/* getattr(obj, name) as a double (any real number): 0 ok, -1 error raised. */
static int attr_double(PyObject *obj, PyObject *name, double *out)
{
    PyObject *v = PyObject_GetAttr(obj, name);
    if (v == NULL)
        return -1;
    *out = PyFloat_AsDouble(v);
    Py_DECREF(v);
    return (*out == -1.0 && PyErr_Occurred()) ? -1 : 0;
}

/* getattr(obj, name) as five doubles (a sequence of five real numbers): 0 ok, -1 error raised. */
static int attr_five(PyObject *obj, PyObject *name, double out[5])
{
    PyObject *v = PyObject_GetAttr(obj, name);
    if (v == NULL)
        return -1;
    PyObject *seq = PySequence_Fast(v, "limits must be sequences of five numbers");
    Py_DECREF(v);
    if (seq == NULL)
        return -1;
    int rc = PySequence_Fast_GET_SIZE(seq) == 5 ? 0 : -1;
    for (Py_ssize_t i = 0; rc == 0 && i < 5; i++) {
        out[i] = PyFloat_AsDouble(PySequence_Fast_GET_ITEM(seq, i));
        if (out[i] == -1.0 && PyErr_Occurred())
            rc = -1;
    }
    if (rc < 0 && !PyErr_Occurred())
        PyErr_SetString(PyExc_ValueError, "limits must be sequences of five numbers");
    Py_DECREF(seq);
    return rc;
}

/* singular.singular_states of Θ' th [rad] with tol 1e-6, as flag bits. */
static long singular_flags(const double th[5], double l2, double l3, double lam5, const double lo[5],
                           const double hi[5], double coupling)
{
    const double tol = 1e-6, c3 = cos(th[3]);
    const double r = l2 * cos(th[1]) + l3 * cos(th[2]) + lam5 * c3;
    const int stretched = fabs(sin(th[2] - th[1])) < tol, roll_vertical = fabs(c3) < tol, on_axis = fabs(r) < tol;
    const double lo5 = coupling != 0.0 ? lo[4] - coupling * th[3] : lo[4];
    const double hi5 = coupling != 0.0 ? hi[4] - coupling * th[3] : hi[4];
    const double t5 = th[4];
    const int twin = (t5 + TWO_PI <= hi5 + tol && fabs(t5 - lo5) <= tol) || (t5 - TWO_PI >= lo5 - tol && fabs(t5 - hi5) <= tol);
    return (stretched ? f_stretched : 0) | (roll_vertical && on_axis ? f_column_roll_aligned : 0)
           | (roll_vertical ? f_roll_vertical : 0) | (on_axis ? f_flange_on_axis : 0) | (twin ? f_theta5_double : 0);
}

/* The pose T (a float64 (4, 4) buffer) into p: 1 finite, 0 an entry is not finite, -1 error raised. */
static int pose_argument(PyObject *T, Pose *p)
{
    Py_buffer view;
    if (PyObject_GetBuffer(T, &view, PyBUF_RECORDS_RO) < 0)
        return -1;
    if (view.ndim != 2 || view.shape[0] != 4 || view.shape[1] != 4 || view.itemsize != 8 || view.format == NULL
        || strcmp(view.format, "d") != 0) {
        PyBuffer_Release(&view);
        PyErr_SetString(PyExc_TypeError, "solve: T must be a float64 array (4, 4)");
        return -1;
    }
    read_pose((const char *)view.buf, view.strides[0], view.strides[1], p);
    PyBuffer_Release(&view);
    const double *e = &p->x[0];
    for (int i = 0; i < 16; i++)
        if (!isfinite(e[i]))
            return 0;
    return 1;
}

/* The eight solutions of one pose in inverse_kinematics_array's order (Θ'1 branch × elbow ×
 * Θ'5 lower, upper) into sols, the reach of each into reach. */
static void twin_solutions(const double th[5], int ok, const Geometry *g, double sols[10], int reach[2])
{
    const double edge = g->coupling != 0.0 ? g->lower5 - g->coupling * th[3] : g->lower5;
    const double alt5 = th[4] < edge + M_PI ? th[4] + TWO_PI : th[4] - TWO_PI;
    for (int i5 = 0; i5 < 2; i5++) {
        memcpy(sols + 5 * i5, th, 5 * sizeof(double));
        sols[5 * i5 + 4] = i5 == 0 ? np_min(th[4], alt5) : np_max(th[4], alt5);
        reach[i5] = ok;
    }
}

/* The four branches in that order (Θ'1 branch × elbow): b = i1 * 2 + ie, flip i1, elbow +1 for ie 0. */
#define BRANCH_FLIP(b) ((b) / 2)
#define BRANCH_ELBOW(b) ((b) % 2 == 0 ? 1 : -1)

static void eight_solutions(const Pose *p, const Geometry *g, double sols[40], int reach[8])
{
    for (int b = 0; b < 4; b++) {
        double th[5];
        const int ok = branch(p, g, BRANCH_FLIP(b), BRANCH_ELBOW(b), th);
        twin_solutions(th, ok, g, sols + 10 * b, reach + 2 * b);
    }
}

/* np.ndarray(shape, dtype, buf, offset): a view of the record's buffer; NULL with an error set. */
static PyObject *view_of(PyObject *buf, PyObject *shape, PyObject *dtype, PyObject *offset)
{
    PyObject *args[4] = {shape, dtype, buf, offset};
    return PyObject_Vectorcall(ndarray_type, args, 4, NULL);
}

/* A numpy float64 of v; NULL with an error set. */
static PyObject *float64_of(double v)
{
    PyObject *f = PyFloat_FromDouble(v);
    if (f == NULL)
        return NULL;
    PyObject *r = PyObject_CallOneArg(float64_type, f);
    Py_DECREF(f);
    return r;
}

/* The record from its fields (new references, stolen; a NULL one means an error is set): as the
 * dataclass's __init__ makes it, object.__new__ and then object.__setattr__ of each field. */
static PyObject *make_record(PyObject *values[N_FIELDS])
{
    PyObject *rec = NULL;
    int ok = 1;
    for (int i = 0; i < N_FIELDS; i++)
        ok = ok && values[i] != NULL;
    if (ok)
        rec = ((PyTypeObject *)result_type)->tp_alloc((PyTypeObject *)result_type, 0);
    for (int i = 0; i < N_FIELDS; i++) {
        if (rec != NULL && PyObject_GenericSetAttr(rec, field_name[i], values[i]) < 0)
            Py_CLEAR(rec);
        Py_XDECREF(values[i]);
    }
    return rec;
}

/* The limit test of solve(): which of the eight solutions are valid (into ok), whether any is, and
 * the first valid one's index (0 where none is) into *pick. */
static int valid_solutions(const double sols[40], const int reach[8], double rot_err, const double lo[5],
                           const double hi[5], double coupling, double ltol, char ok[8], int *pick)
{
    int any_ok = 0;
    *pick = 0;
    for (int k = 0; k < 8; k++) {
        const double *t = sols + 5 * k;
        int in = reach[k] && rot_err <= rotation_tol;
        for (int j = 0; j < 5 && in; j++) {
            const double v = (j == 4 && coupling != 0.0) ? t[4] + coupling * t[3] : t[j];
            in = v >= lo[j] - ltol && v <= hi[j] + ltol;
        }
        ok[k] = (char)in;
        if (in && !any_ok) {
            any_ok = 1;
            *pick = k;
        }
    }
    return any_ok;
}

/* One pose's record entries from its eight solutions (solve() and many_finish): which are valid
 * (ok), the first valid (theta), its flags, and whether the pose is valid and reachable. */
static void finish_pose(const double sols[40], const int reach[8], double residual, double rot_err,
                        const Geometry *g, double lam5, const double lo[5], const double hi[5], double ctol,
                        double ltol, char ok[8], double theta[5], int64_t *flags, char *valid, char *any_reach)
{
    int pick, r = 0;
    const int any_ok = valid_solutions(sols, reach, rot_err, lo, hi, g->coupling, ltol, ok, &pick);
    for (int k = 0; k < 8; k++)
        r |= reach[k];
    memcpy(theta, sols + 5 * pick, 5 * sizeof(double));
    *flags = singular_flags(theta, g->l2, g->l3, lam5, lo, hi, g->coupling);
    *valid = (char)(any_ok && fabs(residual) <= ctol);
    *any_reach = (char)r;
}

static PyObject *solve(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    (void)self;
    if (nargs != 6) {
        PyErr_SetString(PyExc_TypeError, "solve() takes 6 arguments");
        return NULL;
    }
    if (result_type == NULL) {
        PyErr_SetString(PyExc_RuntimeError, "solve: configure() first");
        return NULL;
    }
    PyObject *tool = args[1], *limits = args[2], *robot = args[3];
    Pose p;
    const int finite = pose_argument(args[0], &p);
    if (finite <= 0)
        return finite < 0 ? NULL : Py_NewRef(Py_None);
    Geometry g;
    double lam5, lam6, lo[5], hi[5];
    const double ctol = PyFloat_AsDouble(args[4]), ltol = PyFloat_AsDouble(args[5]);
    if (PyErr_Occurred() || attr_double(robot, s_l1, &g.l1) || attr_double(robot, s_l2, &g.l2)
        || attr_double(robot, s_l3, &g.l3) || attr_double(robot, s_lambda5, &lam5) || attr_double(tool, s_l6, &g.l6)
        || attr_double(tool, s_lambda6, &lam6) || attr_five(limits, s_lower, lo) || attr_five(limits, s_upper, hi)
        || attr_double(limits, s_roll_coupling, &g.coupling))
        return NULL;
    g.k = lam5 + lam6;
    g.lower5 = lo[4];
    double sols[40], theta[5];
    int reach[8];
    int64_t flags;
    char any_ok, any_reach;
    eight_solutions(&p, &g, sols, reach);
    const double residual = residual_of(&p, g.l6), rot_err = rotation_error(&p);
    PyObject *buf = PyByteArray_FromStringAndSize(NULL, BUF_BYTES);
    if (buf == NULL)
        return NULL;
    char *bytes = PyByteArray_AS_STRING(buf);
    finish_pose(sols, reach, residual, rot_err, &g, lam5, lo, hi, ctol, ltol, bytes + OFF_OK, theta, &flags, &any_ok,
                &any_reach);
    memcpy(bytes, sols, sizeof(sols));
    memcpy(bytes + OFF_THETA, theta, sizeof(theta));
    memcpy(bytes + OFF_STATES, &flags, sizeof(flags));
    PyObject *v[N_FIELDS];
    v[F_THETA] = view_of(buf, shape_theta, dt_f8, off_theta);
    v[F_VALID] = Py_NewRef(any_ok ? np_true : np_false);
    v[F_RESIDUAL] = float64_of(residual);
    v[F_REACHABLE] = Py_NewRef(any_reach ? np_true : np_false);
    v[F_SOLUTIONS] = view_of(buf, shape_sols, dt_f8, off_sols);
    v[F_SOLUTIONS_VALID] = view_of(buf, shape_ok, dt_bool, off_ok);
    v[F_STATES] = view_of(buf, shape_0d, dt_i8, off_states);
    v[F_LIMITS] = Py_NewRef(limits);
    v[F_POSE] = Py_NewRef(args[0]);
    v[F_TOOL] = Py_NewRef(tool);
    v[F_CONSTRAINT_TOL] = Py_NewRef(args[4]);
    v[F_ROTATION_ERROR] = float64_of(rot_err);
    v[F_ROBOT] = Py_NewRef(robot);
    v[F_LIMIT_TOL] = Py_NewRef(args[5]);
    Py_DECREF(buf);
    return make_record(v);
}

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

/* The limit test of inverse_kinematics_batch on Θ' th: |Θ'j − mid_j| <= half_j for the first
 * n_tested joints (Θ'5 + c·Θ'4 for the fifth; mid 0: no subtraction). */
static int in_limits(const double th[5], double coupling, const double mid[5], const double half[5], int n_tested)
{
    int good = 1;
    for (int j = 0; j < n_tested && good; j++) {
        const double tj = (j == 4 && coupling != 0.0) ? th[4] + coupling * th[3] : th[j];
        good = fabs(mid[j] != 0.0 ? tj - mid[j] : tj) <= half[j];
    }
    return good;
}

/* batch_prepare(blk, S, valid, l1, l2, l3, k, l6, lower5, coupling, constraint_tol)
 *     inverse_kinematics_batch's working branch of a chunk up to the atan2 (branch_args), the
 *     GIL released. blk: poses, float64 (m, 4, 4) (any strides); S: float64 (10, m),
 *     C-contiguous, gets the atan2 arguments y (rows 0-4: Θ'1..Θ'5) and x (rows 5-9); valid:
 *     bool (m,), contiguous, gets reach & |residual| <= constraint_tol & rigid. k = λ5 + λ6 [m]. */
static PyObject *batch_prepare(PyObject *self, PyObject *args)
{
    (void)self;
    PyObject *blk_o, *S_o, *valid_o;
    Geometry g;
    double ctol;
    if (!PyArg_ParseTuple(args, "OOOdddddddd", &blk_o, &S_o, &valid_o, &g.l1, &g.l2, &g.l3, &g.k, &g.l6, &g.lower5,
                          &g.coupling, &ctol))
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
    double *Y = (double *)S.buf, *X = Y + 5 * m;
    char *ok = (char *)V.buf;
    Py_BEGIN_ALLOW_THREADS
    for (Py_ssize_t i = 0; i < m; i++) {
        Pose p;
        double y[5], x[5];
        read_pose(base + i * B.strides[0], B.strides[1], B.strides[2], &p);
        const int reach = branch_args(&p, &g, 0, 1, y, x);
        for (int j = 0; j < 5; j++) {
            Y[j * m + i] = y[j];
            X[j * m + i] = x[j];
        }
        ok[i] = (char)(reach && fabs(residual_of(&p, g.l6)) <= ctol && rotation_error(&p) <= rotation_tol);
    }
    Py_END_ALLOW_THREADS
    PyBuffer_Release(&B);
    PyBuffer_Release(&S);
    PyBuffer_Release(&V);
    Py_RETURN_NONE;
}

/* batch_finish(A, dst, valid, lower5, coupling, mid, half, n_tested)
 *     A: float64 (>= 5, m), C-contiguous: the atan2 of batch_prepare's arguments [rad]; dst:
 *     float64 (m, 5), C-contiguous, gets Θ' with Θ'5 wrapped (wrap5); valid: batch_prepare's,
 *     and-ed with the limit test (in_limits; mid, half: five floats [rad]). GIL released. */
static PyObject *batch_finish(PyObject *self, PyObject *args)
{
    (void)self;
    PyObject *A_o, *dst_o, *valid_o;
    Geometry g = {0};
    double mid[5], half[5];
    int n_tested;
    if (!PyArg_ParseTuple(args, "OOOdd(ddddd)(ddddd)i", &A_o, &dst_o, &valid_o, &g.lower5, &g.coupling, &mid[0],
                          &mid[1], &mid[2], &mid[3], &mid[4], &half[0], &half[1], &half[2], &half[3], &half[4],
                          &n_tested))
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
    const double *th_rows = (const double *)A.buf;
    double *dst = (double *)D.buf;
    char *ok = (char *)V.buf;
    Py_BEGIN_ALLOW_THREADS
    for (Py_ssize_t i = 0; i < m; i++) {
        double *th = dst + 5 * i;
        for (int j = 0; j < 5; j++)
            th[j] = th_rows[j * m + i];
        th[4] = wrap5(th[4], th[3], &g);
        ok[i] = (char)(ok[i] && in_limits(th, g.coupling, mid, half, n_tested));
    }
    Py_END_ALLOW_THREADS
    PyBuffer_Release(&A);
    PyBuffer_Release(&D);
    PyBuffer_Release(&V);
    Py_RETURN_NONE;
}

/* many_prepare(T, S, reach4, residual, rot_err, l1, l2, l3, k, l6, lower5, coupling)
 *     inverse_kinematics of m finite poses, the four branches up to their atan2 (branch_args),
 *     the GIL released: T float64 (m, 4, 4), any strides; S float64 (2, 20, m) C-contiguous gets
 *     the arguments y (S[0]) and x (S[1]), row 5 * b + j for Θ'(j + 1) of branch b (Θ'1 branch ×
 *     elbow); reach4 bool (m, 4), residual and rot_err float64 (m,), C-contiguous.
 * many_finish(A, reach4, residual, rot_err, sols, ok, theta, valid, reach, states, l2, l3, lambda5,
 *             lower5, coupling, lo, hi, constraint_tol, limit_tol)
 *     A float64 (>= 20, m): numpy's atan2 of S; the record's arrays as solve() fills them: sols
 *     (m, 8, 5), ok (m, 8), theta (m, 5) [rad], valid, reach (m,) bool, states int64 (m,). */
static int c_contiguous(const Py_buffer *v)
{
    Py_ssize_t size = v->itemsize;
    for (int d = v->ndim - 1; d >= 0; d--) {
        if (v->strides[d] != size)
            return 0;
        size *= v->shape[d];
    }
    return 1;
}

/* Buffers of obj[i] with ndim[i] dimensions and format fmt[i] ("d", "?", or "q" for int64,
 * also "l"), writable from index first_writable on, C-contiguous from index first_contiguous on,
 * each with m = shape[0] of the first: 1 ok, 0 error set (none held). */
static int get_views(PyObject *const *obj, Py_buffer *v, int n, const int *ndim, const char *fmt,
                     int first_writable, int first_contiguous, const char *what)
{
    int got = 0, ok = 1;
    for (; got < n && ok; got++) {
        const char f = fmt[got];
        ok = PyObject_GetBuffer(obj[got], &v[got], got >= first_writable ? PyBUF_RECORDS : PyBUF_RECORDS_RO) == 0;
        if (!ok)
            break;
        const char *vf = v[got].format;
        ok = v[got].ndim == ndim[got] && vf != NULL && v[got].itemsize == (f == '?' ? 1 : 8)
             && (f == 'q' ? (strcmp(vf, "q") == 0 || strcmp(vf, "l") == 0) : (vf[0] == f && vf[1] == 0))
             && (got < first_contiguous || c_contiguous(&v[got])) && v[got].shape[0] == v[0].shape[0];
        if (!ok)
            PyBuffer_Release(&v[got]);
    }
    if (ok)
        return 1;
    for (int i = 0; i < got; i++)
        PyBuffer_Release(&v[i]);
    if (!PyErr_Occurred())
        PyErr_Format(PyExc_ValueError, "%s: wrong dtype, shape or strides of an array", what);
    return 0;
}

static void release_views(Py_buffer *v, int n)
{
    for (int i = 0; i < n; i++)
        PyBuffer_Release(&v[i]);
}

static PyObject *many_prepare(PyObject *self, PyObject *args)
{
    (void)self;
    PyObject *obj[5];
    Geometry g;
    if (!PyArg_ParseTuple(args, "OOOOOddddddd", &obj[0], &obj[1], &obj[2], &obj[3], &obj[4], &g.l1, &g.l2, &g.l3,
                          &g.k, &g.l6, &g.lower5, &g.coupling))
        return NULL;
    static const int ndim[5] = {3, 3, 2, 1, 1};
    Py_buffer v[5];
    if (!get_views(obj, v, 1, ndim, "d", 1, 1, "many_prepare(T)"))
        return NULL;
    if (!get_views(obj + 2, v + 2, 3, ndim + 2, "?dd", 0, 0, "many_prepare")) {
        release_views(v, 1);
        return NULL;
    }
    if (!get_views(obj + 1, v + 1, 1, ndim + 1, "d", 0, 0, "many_prepare(S)")) {
        release_views(v, 1);
        release_views(v + 2, 3);
        return NULL;
    }
    const Py_ssize_t m = v[0].shape[0];
    if (v[0].shape[1] != 4 || v[0].shape[2] != 4 || v[1].shape[0] != 2 || v[1].shape[1] != 20 || v[1].shape[2] != m
        || !c_contiguous(&v[1]) || v[2].shape[0] != m || v[2].shape[1] != 4 || v[3].shape[0] != m) {
        release_views(v, 5);
        PyErr_SetString(PyExc_ValueError, "many_prepare: T (m, 4, 4), S (2, 20, m), reach4 (m, 4), (m,) arrays");
        return NULL;
    }
    const char *base = (const char *)v[0].buf;
    double *Y = (double *)v[1].buf, *X = Y + 20 * m, *res = (double *)v[3].buf, *rot = (double *)v[4].buf;
    char *r4 = (char *)v[2].buf;
    Py_BEGIN_ALLOW_THREADS
    for (Py_ssize_t i = 0; i < m; i++) {
        Pose p;
        Shared sh;
        read_pose(base + i * v[0].strides[0], v[0].strides[1], v[0].strides[2], &p);
        shared_args(&p, &g, &sh);
        for (int b = 0; b < 4; b++) {
            double y[5], x[5];
            r4[4 * i + b] = (char)branch_from(&p, &g, &sh, BRANCH_FLIP(b), BRANCH_ELBOW(b), y, x);
            for (int j = 0; j < 5; j++) {
                Y[(5 * b + j) * m + i] = y[j];
                X[(5 * b + j) * m + i] = x[j];
            }
        }
        res[i] = residual_of(&p, g.l6);
        rot[i] = rotation_error(&p);
    }
    Py_END_ALLOW_THREADS
    release_views(v, 5);
    Py_RETURN_NONE;
}

static PyObject *many_finish(PyObject *self, PyObject *args)
{
    (void)self;
    PyObject *obj[10];
    Geometry g = {0};
    double lam5, lo[5], hi[5], ctol, ltol;
    if (!PyArg_ParseTuple(args, "OOOOOOOOOOddddd(ddddd)(ddddd)dd", &obj[0], &obj[1], &obj[2], &obj[3], &obj[4],
                          &obj[5], &obj[6], &obj[7], &obj[8], &obj[9], &g.l2, &g.l3, &lam5, &g.lower5, &g.coupling,
                          &lo[0], &lo[1], &lo[2], &lo[3], &lo[4], &hi[0], &hi[1], &hi[2], &hi[3], &hi[4], &ctol, &ltol))
        return NULL;
    static const int ndim[10] = {2, 2, 1, 1, 3, 2, 2, 1, 1, 1};
    Py_buffer v[10];
    if (!get_views(obj, v, 1, ndim, "d", 1, 0, "many_finish(A)")) /* read as C-contiguous (m columns a row) */
        return NULL;
    if (!get_views(obj + 1, v + 1, 9, ndim + 1, "?ddd?d??q", 3, 0, "many_finish")) {
        release_views(v, 1);
        return NULL;
    }
    const Py_ssize_t m = v[1].shape[0];
    if (v[0].shape[0] < 20 || v[0].shape[1] != m || v[1].shape[1] != 4 || v[4].shape[1] != 8 || v[4].shape[2] != 5
        || v[5].shape[1] != 8 || v[6].shape[1] != 5) {
        release_views(v, 10);
        PyErr_SetString(PyExc_ValueError, "many_finish: A (>= 20, m), reach4 (m, 4), sols (m, 8, 5), ok (m, 8), "
                                          "theta (m, 5), the others (m,)");
        return NULL;
    }
    const double *A = (const double *)v[0].buf, *res = (const double *)v[2].buf, *rot = (const double *)v[3].buf;
    const char *r4 = (const char *)v[1].buf;
    double *sols = (double *)v[4].buf, *theta = (double *)v[6].buf;
    char *ok = (char *)v[5].buf, *valid = (char *)v[7].buf, *reach = (char *)v[8].buf;
    int64_t *states = (int64_t *)v[9].buf;
    Py_BEGIN_ALLOW_THREADS
    for (Py_ssize_t i = 0; i < m; i++) {
        double *s = sols + 40 * i;
        int r8[8];
        for (int b = 0; b < 4; b++) {
            double th[5];
            for (int j = 0; j < 5; j++)
                th[j] = A[(5 * b + j) * m + i];
            th[4] = wrap5(th[4], th[3], &g);
            twin_solutions(th, r4[4 * i + b], &g, s + 10 * b, r8 + 2 * b);
        }
        finish_pose(s, r8, res[i], rot[i], &g, lam5, lo, hi, ctol, ltol, ok + 8 * i, theta + 5 * i, states + i,
                    valid + i, reach + i);
    }
    Py_END_ALLOW_THREADS
    release_views(v, 10);
    Py_RETURN_NONE;
}

/* field_names (a tuple of str) holds exactly FIELDS: 0, or -1 with an error set. */
static int check_fields(PyObject *names)
{
    if (!PyTuple_Check(names) || PyTuple_GET_SIZE(names) != N_FIELDS) {
        PyErr_Format(PyExc_ValueError, "configure: the record must have the %d fields solve() fills", N_FIELDS);
        return -1;
    }
    for (int i = 0; i < N_FIELDS; i++) {
        const int has = PySequence_Contains(names, field_name[i]);
        if (has <= 0) {
            if (has == 0)
                PyErr_Format(PyExc_ValueError, "configure: the record has no field %s", FIELDS[i]);
            return -1;
        }
    }
    return 0;
}

/* The dtype of the numpy scalar type t (np.dtype(t), from an instance's .dtype); NULL with an error set. */
static PyObject *dtype_of(PyObject *t)
{
    PyObject *zero = PyObject_CallOneArg(t, Py_False);
    if (zero == NULL)
        return NULL;
    PyObject *dt = PyObject_GetAttrString(zero, "dtype");
    Py_DECREF(zero);
    return dt;
}

/* The dtypes, shapes and offsets of the record's views and np.True_, np.False_ (from the
 * scalar types float64, bool_, int64): 0, or -1 with an error set. */
static int make_constants(PyObject *f8, PyObject *b1, PyObject *i8)
{
    if (dt_f8 != NULL) /* made at the first configure() */
        return 0;
    if ((dt_f8 = dtype_of(f8)) == NULL || (dt_bool = dtype_of(b1)) == NULL || (dt_i8 = dtype_of(i8)) == NULL
        || (np_true = PyObject_CallOneArg(b1, Py_True)) == NULL || (np_false = PyObject_CallOneArg(b1, Py_False)) == NULL)
        return -1;
    shape_sols = Py_BuildValue("(ii)", 8, 5);
    shape_theta = Py_BuildValue("(i)", 5);
    shape_ok = Py_BuildValue("(i)", 8);
    shape_0d = PyTuple_New(0);
    off_sols = PyLong_FromLong(0);
    off_theta = PyLong_FromLong(OFF_THETA);
    off_states = PyLong_FromLong(OFF_STATES);
    off_ok = PyLong_FromLong(OFF_OK);
    if (!shape_sols || !shape_theta || !shape_ok || !shape_0d || !off_sols || !off_theta || !off_states || !off_ok) {
        PyErr_NoMemory();
        return -1;
    }
    return 0;
}

static PyObject *configure(PyObject *self, PyObject *args)
{
    (void)self;
    PyObject *rtype, *names, *nd, *f8, *b1, *i8;
    if (!PyArg_ParseTuple(args, "dlllllOOOOOO", &rotation_tol, &f_stretched, &f_column_roll_aligned, &f_roll_vertical,
                          &f_flange_on_axis, &f_theta5_double, &rtype, &names, &nd, &f8, &b1, &i8))
        return NULL;
    if (!PyType_Check(rtype) || !PyType_Check(nd) || !PyType_Check(f8) || !PyType_Check(b1) || !PyType_Check(i8)) {
        PyErr_SetString(PyExc_TypeError, "configure: result_type, ndarray, float64, bool_, int64 must be types");
        return NULL;
    }
    if (check_fields(names) < 0)
        return NULL;
    Py_XSETREF(ndarray_type, Py_NewRef(nd));
    Py_XSETREF(float64_type, Py_NewRef(f8));
    if (make_constants(f8, b1, i8) < 0)
        return NULL;
    Py_XSETREF(result_type, Py_NewRef(rtype));
    configured = 1;
    Py_RETURN_NONE;
}

static PyMethodDef methods[] = {
    {"solve", (PyCFunction)(void (*)(void))solve, METH_FASTCALL,
     "solve(T, tool, limits, robot, constraint_tol, limit_tol): one pose's eight solutions as the finished "
     "record (configure's result_type); None where an entry of T is not finite."},
    {"many_prepare", many_prepare, METH_VARARGS,
     "many_prepare(T, S, reach4, residual, rot_err, l1, l2, l3, k, l6, lower5, coupling): the four branches "
     "of m finite poses up to the atan2: their arguments into S (2, 20, m)."},
    {"many_finish", many_finish, METH_VARARGS,
     "many_finish(A, reach4, residual, rot_err, sols, ok, theta, valid, reach, states, l2, l3, lambda5, lower5, "
     "coupling, lo, hi, constraint_tol, limit_tol): the record's arrays from the atan2 A of many_prepare's S."},
    {"batch_prepare", batch_prepare, METH_VARARGS,
     "batch_prepare(blk, S, valid, l1, l2, l3, k, l6, lower5, coupling, constraint_tol): a chunk's working "
     "branch up to the atan2: their arguments into S (10, m), reach & residual & rigidity into valid (m,)."},
    {"batch_finish", batch_finish, METH_VARARGS,
     "batch_finish(A, dst, valid, lower5, coupling, mid, half, n_tested): Θ' [rad] from the atan2 A into dst "
     "(m, 5), Θ'5 wrapped, the limit test and-ed into valid."},
    {"configure", configure, METH_VARARGS,
     "configure(rotation_tol, five flag values, result_type, field_names, ndarray, float64, bool_, int64): the "
     "module constants and the types solve() builds its record with (once, at import)."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_ik1", "The closed-form inverse kinematics of one branch of one pose, in C.", -1,
    methods, NULL, NULL, NULL, NULL,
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
    for (int i = 0; i < N_FIELDS; i++)
        INTERN(field_name[i], FIELDS[i]);
#undef INTERN
    return PyModule_Create(&module);
}
