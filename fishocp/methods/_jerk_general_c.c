/* Compiled twin of the row solve of fishocp.methods.jerk_rows (brake pre-phase, rest and
 * rest-to-rest detection, the extremal chain of _jerk_chain.h, structure codes and jerks) and of
 * fishocp.methods.jerk_chain.time_optimal.  Same operations in the same order as the numpy path
 * (see _jerk_chain.h); tests/test_jerk_compiled.py compares the two.
 *
 * Plain CPython API and the buffer protocol: no numpy headers are needed to build it.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include "_jerk_chain.h"

/* ------------------------------------------------------------------------------------------ brake */
/* jerk_brake._velocity_brake: a velocity above vM (or heading above it), jerk -J then hold am */
static void velocity_brake(double v0, double a0, double vM, double vm, double am, double J, double *b0, double *b1)
{
    double t_am = (a0 - am) / J;
    double t_vM = a0 / J + sqrt(npmax(a0 * a0 + 2.0 * J * (v0 - vM), 0.0)) / J;
    double t_vm = a0 / J + sqrt(npmax(0.5 * a0 * a0 + J * (v0 - vm), 0.0)) / J;
    double t_v = npmin(t_vM, t_vm);
    int hold = t_am < t_v;
    if (hold) {
        double v_am = v0 + t_am * (a0 - 0.5 * J * t_am);
        *b0 = npmax(t_am, 0.0);
        *b1 = npmax(npmin((v_am - vM) / (-am), am / (2.0 * J) - (v_am - vm) / am), 0.0);
    } else {
        *b0 = npmax(t_v, 0.0);
        *b1 = 0.0;
    }
}

/* jerk_brake._acceleration_brake: a0 > aM, jerk -J down to aM, then as velocity_brake or hold aM */
static void acceleration_brake(double v0, double a0, double vM, double vm, double aM, double am, double J,
                               double *b0, double *b1)
{
    double t_aM = (a0 - aM) / J;
    double v_aM = v0 + t_aM * (a0 - 0.5 * J * t_aM);
    int over = v0 + a0 * a0 / (2.0 * J) > vM;
    if (over) {
        velocity_brake(v0, a0, vM, vm, am, J, b0, b1);
        return;
    }
    *b0 = t_aM;
    *b1 = (v_aM < vm) ? npmax(npmin((vm - v_aM) / aM, (vM - v_aM) / aM - aM / (2.0 * J)), 0.0) : 0.0;
}

/* jerk_brake.brake: the pre-phase (t0, t1) with jerks (j0, 0); zeros where none is needed */
static void brake(double v0, double a0, double J, double vmax, double vmin, double amax, double amin, double *t0,
                  double *t1, double *j0)
{
    double top = v0 + a0 * a0 / (2.0 * J);
    double bot = v0 - a0 * a0 / (2.0 * J);
    int acc_hi = a0 > amax;
    int acc_lo = !acc_hi && (a0 < amin);
    int vel_hi = !acc_hi && !acc_lo && (((v0 > vmax) && (bot > vmin)) || ((a0 > 0.0) && (top > vmax)));
    int vel_lo = !acc_hi && !acc_lo && !vel_hi && (((v0 < vmin) && (top < vmax)) || ((a0 < 0.0) && (bot < vmin)));
    *t0 = 0.0;
    *t1 = 0.0;
    *j0 = 0.0;
    if (!(acc_hi || acc_lo || vel_hi || vel_lo))
        return;
    int hi = acc_hi || vel_hi;  /* "too high" rows as they are, "too low" rows mirrored */
    double s = hi ? 1.0 : -1.0;
    double vv = s * v0, aa = s * a0;
    double vMs = hi ? vmax : -vmin, vms = hi ? vmin : -vmax;
    double aMs = hi ? amax : -amin, ams = hi ? amin : -amax;
    if (acc_hi || acc_lo)
        acceleration_brake(vv, aa, vMs, vms, aMs, ams, J, t0, t1);
    else
        velocity_brake(vv, aa, vMs, vms, ams, J, t0, t1);
    *j0 = -s * J;
}

/* ------------------------------------------------------------------------------------------ rows */
enum { KIND_GENERAL = 0, KIND_REST = 1, KIND_REST_TO_REST = 2, KIND_BRAKED = 4 };
static const double UNIT_JERK[7] = {1.0, 0.0, -1.0, 0.0, -1.0, 0.0, 1.0};
static const int8_t PLATEAU_CODE[4] = {0, 6, 4, 2}; /* jerk_rows._PLATEAU_CODE */
#define BRAKE_OFFSET 8 /* jerk_rows._BRAKE_OFFSET */

/* One row of jerk_general.solve_general_batch: returns its kind; fills final_time (inf: no profile),
 * code (of jerk_rows.codes; the caller sets rest rows to "rest"), durations, jerks, brake
 * durations and jerks -- rest-to-rest rows get zeros, the caller fills them with the closed form
 * of jerk_rest. */
static int general_row(const double *in, double *final_time, int8_t *code, double *d, double *jerk, double *tb,
                       double *jb)
{
    const double P0 = in[0], V0 = in[1], A0 = in[2], PF = in[3], VF = in[4], AF = in[5], J = in[6];
    const double VMAX = in[7], VMIN = in[8], AMAX = in[9], AMIN = in[10];
    double t0, t1, j0;
    brake(V0, A0, J, VMAX, VMIN, AMAX, AMIN, &t0, &t1, &j0);
    const int braked = (t0 > 0.0) || (t1 > 0.0);
    double pd = PF - P0, vs = V0, as = A0;
    if (braked) {
        double p = t0 * (V0 + t0 * (0.5 * A0 + j0 * t0 / 6.0));
        double v = V0 + t0 * (A0 + 0.5 * j0 * t0);
        double a = A0 + j0 * t0;
        pd = (PF - P0) - (p + t1 * (v + 0.5 * a * t1));
        vs = v + a * t1;
        as = a;
    }
    tb[0] = t0; tb[1] = t1; jb[0] = j0; jb[1] = 0.0;
    const int kind_b = braked ? KIND_BRAKED : 0;
    if ((pd == 0.0) && (vs == VF) && (as == AF)) {
        memset(d, 0, 7 * sizeof(double));
        for (int k = 0; k < 7; k++)
            jerk[k] = J * UNIT_JERK[k] + 0.0;
        *final_time = (0.0 + t0) + t1;
        *code = (int8_t)(braked ? BRAKE_OFFSET : 0);  /* the caller names the structure "rest" */
        return KIND_REST | kind_b;
    }
    if ((vs == 0.0) && (as == 0.0) && (VF == 0.0) && (AF == 0.0) && (VMIN == -VMAX) && (AMIN == -AMAX)) {
        memset(d, 0, 7 * sizeof(double));
        memset(jerk, 0, 7 * sizeof(double));
        *final_time = 0.0;
        *code = 0;
        return KIND_REST_TO_REST | kind_b;
    }
    const double row[11] = {pd, vs, as, VF, AF, J, VMAX, VMIN, AMAX, AMIN, fabs(P0) + fabs(PF)};
    row_out_t r;
    time_optimal_row(row, &r);
    memcpy(d, r.d, sizeof r.d);
    const double sJ = r.sign * J;
    for (int k = 0; k < 7; k++)
        jerk[k] = sJ * UNIT_JERK[k] + 0.0;
    *final_time = (r.T + t0) + t1;
    *code = (int8_t)(PLATEAU_CODE[2 * (d[1] > 0.0) + (d[5] > 0.0)] + (d[3] > 0.0) + (braked ? BRAKE_OFFSET : 0));
    return KIND_GENERAL | kind_b;
}

/* ------------------------------------------------------------------------------------------ Python */
/* A contiguous buffer of count values of the given format (or of one value, if one may stand for all). */
static int get_array(PyObject *obj, Py_buffer *view, int writable, const char *format, Py_ssize_t count,
                     int one_allowed, const char *name)
{
    int flags = PyBUF_C_CONTIGUOUS | PyBUF_FORMAT | (writable ? PyBUF_WRITABLE : 0);
    if (PyObject_GetBuffer(obj, view, flags) < 0)
        return -1;
    if (view->format == NULL || strcmp(view->format, format) != 0
        || (view->len != count * view->itemsize && !(one_allowed && view->len == view->itemsize))) {
        PyErr_Format(PyExc_ValueError, "%s: expected a contiguous %s buffer of %zd%s values of format '%s'", name,
                     writable ? "writable" : "readable", count, one_allowed ? " (or 1)" : "", format);
        PyBuffer_Release(view);
        return -1;
    }
    return 0;
}

/* The buffers of a call: nargs arguments, the first n_in inputs (float64, n values or one), then the
 * outputs (writable); formats[k] is 'd' (float64) or 'b' (int8), width[k] the values per row.  The first
 * output (float64, one per row) sets n.  On failure every buffer taken is released and -1 returned. */
static int get_views(PyObject *args, const char *fname, int nargs, int n_in, const char *const *names,
                     const char *formats, const int *width, Py_buffer *view, Py_ssize_t *n)
{
    if (!PyTuple_Check(args) || PyTuple_GET_SIZE(args) != nargs) {
        PyErr_Format(PyExc_TypeError, "%s() takes %d arguments", fname, nargs);
        return -1;
    }
    Py_buffer first;
    if (PyObject_GetBuffer(PyTuple_GET_ITEM(args, n_in), &first, PyBUF_C_CONTIGUOUS | PyBUF_WRITABLE) < 0)
        return -1;
    *n = first.len / (Py_ssize_t)sizeof(double);
    PyBuffer_Release(&first);
    for (int k = 0; k < nargs; k++) {
        const char format[2] = {formats[k], '\0'};
        if (get_array(PyTuple_GET_ITEM(args, k), &view[k], k >= n_in, format, width[k] * *n, k < n_in, names[k]) < 0) {
            while (k-- > 0)
                PyBuffer_Release(&view[k]);
            return -1;
        }
    }
    return 0;
}

static void release_views(Py_buffer *view, int nargs)
{
    for (int k = 0; k < nargs; k++)
        PyBuffer_Release(&view[k]);
}

/* Input k of row i (a one-value input stands for every row). */
#define INPUT(view, k, i) (((const double *)(view)[k].buf)[(view)[k].len == (view)[k].itemsize ? 0 : (i)])

/* time_optimal(pd, v0, a0, vf, af, J, vmax, vmin, amax, amin, pscale, T, sign, durations, family) -> None
 * Inputs: float64 buffers of n values each (or of one value for every row); outputs T, sign float64 (n),
 * durations float64 (n, 7) C order, family int8 (n) -- the outputs of jerk_chain.time_optimal. */
static PyObject *py_time_optimal(PyObject *Py_UNUSED(self), PyObject *args)
{
    static const char *const names[15] = {"pd", "v0", "a0", "vf", "af", "J", "vmax", "vmin", "amax", "amin",
                                          "pscale", "T", "sign", "durations", "family"};
    static const int width[15] = {1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 7, 1};
    Py_buffer view[15];
    Py_ssize_t n;
    if (get_views(args, "time_optimal", 15, 11, names, "ddddddddddddddb", width, view, &n) < 0)
        return NULL;
    double *T = (double *)view[11].buf, *S = (double *)view[12].buf, *D = (double *)view[13].buf;
    int8_t *F = (int8_t *)view[14].buf;
    Py_BEGIN_ALLOW_THREADS
    for (Py_ssize_t i = 0; i < n; i++) {
        double in[11];
        row_out_t r;
        for (int k = 0; k < 11; k++)
            in[k] = INPUT(view, k, i);
        time_optimal_row(in, &r);
        T[i] = r.T;
        S[i] = r.sign;
        memcpy(D + 7 * i, r.d, sizeof r.d);
        F[i] = r.family;
    }
    Py_END_ALLOW_THREADS
    release_views(view, 15);
    Py_RETURN_NONE;
}

/* solve_rows(p0, v0, a0, pf, vf, af, J, vmax, vmin, amax, amin,
 *            final_time, code, durations, jerks, brake_durations, brake_jerks, kind) -> None
 * Inputs: float64 buffers of n values each, or of one value for every row (validated by the caller);
 * outputs final_time float64 (n), code int8 (n), durations and jerks float64 (n, 7), brake_durations and
 * brake_jerks float64 (n, 2), kind int8 (n): 0 general, 1 rest, 2 rest to rest (left for the caller),
 * + 4 when braked. */
static PyObject *py_solve_rows(PyObject *Py_UNUSED(self), PyObject *args)
{
    static const char *const names[18] = {"p0", "v0", "a0", "pf", "vf", "af", "J", "vmax", "vmin", "amax",
                                          "amin", "final_time", "code", "durations", "jerks", "brake_durations",
                                          "brake_jerks", "kind"};
    static const int width[18] = {1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 7, 7, 2, 2, 1};
    Py_buffer view[18];
    Py_ssize_t n;
    if (get_views(args, "solve_rows", 18, 11, names, "dddddddddddd" "bddddb", width, view, &n) < 0)
        return NULL;
    double *FT = (double *)view[11].buf, *D = (double *)view[13].buf, *JK = (double *)view[14].buf;
    double *TB = (double *)view[15].buf, *JB = (double *)view[16].buf;
    int8_t *C = (int8_t *)view[12].buf, *K = (int8_t *)view[17].buf;
    Py_BEGIN_ALLOW_THREADS
    for (Py_ssize_t i = 0; i < n; i++) {
        double in[11];
        for (int k = 0; k < 11; k++)
            in[k] = INPUT(view, k, i);
        K[i] = (int8_t)general_row(in, FT + i, C + i, D + 7 * i, JK + 7 * i, TB + 2 * i, JB + 2 * i);
    }
    Py_END_ALLOW_THREADS
    release_views(view, 18);
    Py_RETURN_NONE;
}

/* solve_one(out, p0, v0, a0, pf, vf, af, J, vmax, vmin, amax, amin) -> (kind, code, final_time): one row of
 * solve_rows from eleven floats (validated by the caller) into out, a writable float64 buffer of 24 values:
 * the start and target states (6), durations (7), jerks (7), brake durations (2) and brake jerks (2).  The
 * same general_row as solve_rows: equal numbers. */
static PyObject *py_solve_one(PyObject *Py_UNUSED(self), PyObject *const *args, Py_ssize_t nargs)
{
    if (nargs != 12) {
        PyErr_SetString(PyExc_TypeError, "solve_one() takes an output buffer and 11 floats");
        return NULL;
    }
    double in[11];
    for (int k = 0; k < 11; k++) {
        in[k] = PyFloat_AsDouble(args[k + 1]);
        if (in[k] == -1.0 && PyErr_Occurred())
            return NULL;
    }
    Py_buffer view;
    if (get_array(args[0], &view, 1, "d", 24, 0, "out") < 0)
        return NULL;
    double *x = (double *)view.buf, final_time;
    int8_t code;
    memcpy(x, in, 6 * sizeof(double));
    const int kind = general_row(in, &final_time, &code, x + 6, x + 13, x + 20, x + 22);
    PyBuffer_Release(&view);
    return Py_BuildValue("(iid)", kind, (int)code, final_time);
}

static PyMethodDef methods[] = {
    {"time_optimal", py_time_optimal, METH_VARARGS,
     "time_optimal(pd, v0, a0, vf, af, J, vmax, vmin, amax, amin, pscale, T, sign, durations, family): the "
     "extremal chain of every row into the outputs."},
    {"solve_rows", py_solve_rows, METH_VARARGS,
     "solve_rows(p0, v0, a0, pf, vf, af, J, vmax, vmin, amax, amin, final_time, code, durations, jerks, "
     "brake_durations, brake_jerks, kind): the rows of jerk_general.solve_general_batch into the outputs."},
    {"solve_one", (PyCFunction)(void (*)(void))py_solve_one, METH_FASTCALL,
     "solve_one(out, p0, v0, a0, pf, vf, af, J, vmax, vmin, amax, amin) -> (kind, code, final_time): one row "
     "of solve_rows into out (24 float64: start and target states, durations, jerks, brake durations and jerks)."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_jerk_general_c",
    "Compiled kernel of the time-optimal jerk-limited profiles between arbitrary states (the numpy path's twin).",
    -1, methods, NULL, NULL, NULL, NULL,
};

PyMODINIT_FUNC PyInit__jerk_general_c(void)
{
    return PyModule_Create(&module);
}
