/* Rest-to-rest jerk-limited profiles (Eq. 5.33-5.37), one pass per row: the compiled twin of
 * fishocp.methods.jerk_rest._phase_times / fishocp.methods.jerk_profiles.solve_batch.
 *
 * Every value is computed by the same IEEE operations in the same order as the numpy
 * expressions (no fused multiply-add: built with -ffp-contract=off; sqrt is correctly rounded
 * in both), and the cube root is handed in by the caller from numpy's own np.cbrt, so the
 * results are bit for bit those of the numpy path (tests/test_jerk_profiles.py checks it).
 * Only the selected branch of each np.where is evaluated here; its operations are the same.
 *
 * Plain CPython API and the buffer protocol: no numpy headers are needed to build it.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <stdint.h>
#include <string.h>
#ifdef __SSE2__
#include <emmintrin.h>
#endif

#define TOUCH (1.0 + 16.0 * 2.220446049250313e-16)
/* tj_free = cbrt(|p1 - p0| / 2J) below this (just above the cube root of the smallest normal float, 2.8126e-103):
 * the ratio may be subnormal, its cube root short of digits */
#define RANGE_TJ 2.82e-103

/* A read-only float64 input: n values, or one value broadcast to every row. */
typedef struct {
    Py_buffer view;
    const double *data;
    Py_ssize_t step;
} input_t;

static int get_input(PyObject *obj, Py_ssize_t n, input_t *in, const char *name)
{
    if (PyObject_GetBuffer(obj, &in->view, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT) < 0)
        return -1;
    Py_ssize_t len = in->view.len / (Py_ssize_t)sizeof(double);
    if (in->view.itemsize != (Py_ssize_t)sizeof(double) || in->view.format == NULL
        || strcmp(in->view.format, "d") != 0 || (len != n && len != 1)) {
        PyErr_Format(PyExc_ValueError, "%s: expected a contiguous float64 buffer of %zd or 1 values", name, n);
        PyBuffer_Release(&in->view);
        return -1;
    }
    in->data = (const double *)in->view.buf;
    in->step = (len == 1) ? 0 : 1;
    return 0;
}

static int get_output(PyObject *obj, Py_ssize_t nbytes, Py_buffer *view, const char *name)
{
    if (PyObject_GetBuffer(obj, view, PyBUF_C_CONTIGUOUS | PyBUF_WRITABLE) < 0)
        return -1;
    if (view->len != nbytes) {
        PyErr_Format(PyExc_ValueError, "%s: expected a writable contiguous buffer of %zd bytes", name, nbytes);
        PyBuffer_Release(view);
        return -1;
    }
    return 0;
}

/* rest_batch(p0, p1, J, A, V, tj_free, final_time, code, durations, phase_jerk) -> flags
 * Inputs: float64 buffers of n (or 1) values; tj_free = cbrt(|p1 - p0| / (2 J)) as numpy
 * computes it (its cbrt may be a SIMD one that differs from the C library's in the last bits).
 * Outputs: final_time float64 (n), code int8 (n), durations float64 (n, 7) C order,
 * phase_jerk float64 (n) = copysign(J, p1 - p0).
 * flags: bit 0 some p0/p1 not finite, bit 1 some J not finite and > 0, bit 2 some A not > 0,
 * bit 3 some V not > 0, bit 4 some p1 == p0 (the caller names the field then), bit 5 some moving row
 * whose final time is not in (0, inf) or whose tj_free is below RANGE_TJ (|p1 - p0| / 2J near or below the
 * smallest normal float: the caller finds the rows and refuses or masks them). */
static PyObject *rest_batch(PyObject *Py_UNUSED(self), PyObject *args)
{
    PyObject *o[10];
    if (!PyArg_UnpackTuple(args, "rest_batch", 10, 10, &o[0], &o[1], &o[2], &o[3], &o[4], &o[9], &o[5], &o[6], &o[7],
                           &o[8]))
        return NULL;
    Py_buffer tview, cview, dview, jview;
    /* the first output defines n */
    if (PyObject_GetBuffer(o[5], &tview, PyBUF_C_CONTIGUOUS | PyBUF_WRITABLE | PyBUF_FORMAT) < 0)
        return NULL;
    if (tview.itemsize != (Py_ssize_t)sizeof(double) || tview.format == NULL || strcmp(tview.format, "d") != 0) {
        PyErr_SetString(PyExc_ValueError, "final_time: expected a writable contiguous float64 buffer");
        PyBuffer_Release(&tview);
        return NULL;
    }
    Py_ssize_t n = tview.len / (Py_ssize_t)sizeof(double);
    input_t in[6];
    const char *names[6] = {"p0", "p1", "J", "A", "V", "tj_free"};
    int k, got = 0;
    PyObject *result = NULL;
    int have_c = 0, have_d = 0, have_j = 0;
    for (k = 0; k < 6; k++) {
        if (get_input(o[k < 5 ? k : 9], n, &in[k], names[k]) < 0)
            goto done;
        got++;
    }
    if (get_output(o[6], n, &cview, "code") < 0)
        goto done;
    have_c = 1;
    if (get_output(o[7], 7 * n * (Py_ssize_t)sizeof(double), &dview, "durations") < 0)
        goto done;
    have_d = 1;
    if (get_output(o[8], n * (Py_ssize_t)sizeof(double), &jview, "phase_jerk") < 0)
        goto done;
    have_j = 1;
    {
        const double *P0 = in[0].data, *P1 = in[1].data, *JJ = in[2].data, *AA = in[3].data, *VV = in[4].data;
        const double *TF = in[5].data;
        const Py_ssize_t s0 = in[0].step, s1 = in[1].step, sj = in[2].step, sa = in[3].step, sv = in[4].step;
        const Py_ssize_t sf = in[5].step;
        int bad_p = 0, bad_j = 0, bad_a = 0, bad_v = 0, same = 0, range = 0;
        double *T = (double *)tview.buf, *D = (double *)dview.buf, *PJ = (double *)jview.buf;
        int8_t *C = (int8_t *)cview.buf;
        Py_BEGIN_ALLOW_THREADS
        int a_inf = n > 0 && AA[0] == INFINITY;  /* A = inf on every row (a scalar, or an array of inf) */
        for (Py_ssize_t i = 1; a_inf && sa == 1 && i < n; i++)
            a_inf = AA[i] == INFINITY;
        if (a_inf && s0 == 1 && s1 == 1 && sj == 1 && sv == 1 && sf == 1) {
            /* A = inf throughout (the buoyancy device has none): no plateau is ever selected and
             * reaching V never needs one, so Ta = 0 and tj_vel = sqrt(V / J) (the values the general
             * formulas select for A = inf, by the same operations) */
            long flags = 0;
            Py_ssize_t i = 0;
#ifdef __SSE2__
            /* two rows per step: the same IEEE operations, selections by masks instead of branches */
            const __m128d sign = _mm_set1_pd(-0.0), zero = _mm_setzero_pd(), touch = _mm_set1_pd(TOUCH);
            const __m128d two = _mm_set1_pd(2.0), four = _mm_set1_pd(4.0);
            const __m128d inf = _mm_set1_pd(INFINITY), range_tj = _mm_set1_pd(RANGE_TJ);
            int fin = 3, jok = 3, vok = 3, eq = 0, out = 0;
            for (; i + 2 <= n; i += 2) {
                const __m128d p0 = _mm_loadu_pd(P0 + i), p1 = _mm_loadu_pd(P1 + i);
                const __m128d jerk = _mm_loadu_pd(JJ + i), vel = _mm_loadu_pd(VV + i), tf = _mm_loadu_pd(TF + i);
                const __m128d delta = _mm_sub_pd(p1, p0);
                const __m128d dist = _mm_andnot_pd(sign, delta);
                fin &= _mm_movemask_pd(_mm_and_pd(_mm_cmpeq_pd(_mm_sub_pd(p0, p0), zero),
                                                  _mm_cmpeq_pd(_mm_sub_pd(p1, p1), zero)));
                jok &= _mm_movemask_pd(_mm_and_pd(_mm_cmpeq_pd(_mm_sub_pd(jerk, jerk), zero), _mm_cmpgt_pd(jerk, zero)));
                vok &= _mm_movemask_pd(_mm_cmpgt_pd(vel, zero));
                eq |= _mm_movemask_pd(_mm_cmpeq_pd(p1, p0));
                const __m128d tj_vel = _mm_sqrt_pd(_mm_div_pd(vel, jerk));
                const __m128d d_vel = _mm_mul_pd(vel, _mm_add_pd(_mm_mul_pd(two, tj_vel), zero));
                const __m128d cruise = _mm_cmpgt_pd(dist, _mm_mul_pd(d_vel, touch));
                const __m128d q = _mm_div_pd(_mm_sub_pd(dist, d_vel), vel);
                const __m128d tv = _mm_and_pd(cruise, q);  /* +0.0 off the cruise */
                const __m128d tj = _mm_or_pd(_mm_and_pd(cruise, tj_vel), _mm_andnot_pd(cruise, tf));
                const __m128d t = _mm_add_pd(_mm_mul_pd(tj, four), tv);
                _mm_storeu_pd(T + i, t);
                out |= _mm_movemask_pd(_mm_and_pd(_mm_cmpgt_pd(dist, zero), _mm_or_pd(
                    _mm_or_pd(_mm_cmpngt_pd(t, zero), _mm_cmpnlt_pd(t, inf)), _mm_cmplt_pd(tf, range_tj))));
                const int cm = _mm_movemask_pd(_mm_cmpgt_pd(tv, zero));
                C[i] = (int8_t)(cm & 1);
                C[i + 1] = (int8_t)(cm >> 1);
                _mm_storeu_pd(PJ + i, _mm_or_pd(_mm_andnot_pd(sign, jerk), _mm_and_pd(sign, delta)));
                double *d = D + 7 * i;  /* rows i and i + 1: 14 consecutive doubles */
                _mm_storeu_pd(d, _mm_unpacklo_pd(tj, zero));                 /* tj0, 0 */
                _mm_storeu_pd(d + 2, _mm_unpacklo_pd(tj, tv));               /* tj0, tv0 */
                _mm_storeu_pd(d + 4, _mm_unpacklo_pd(tj, zero));             /* tj0, 0 */
                _mm_storeu_pd(d + 6, tj);                                    /* tj0, tj1 */
                _mm_storeu_pd(d + 8, _mm_unpackhi_pd(zero, tj));             /* 0, tj1 */
                _mm_storeu_pd(d + 10, _mm_unpackhi_pd(tv, tj));              /* tv1, tj1 */
                _mm_storeu_pd(d + 12, _mm_unpackhi_pd(zero, tj));            /* 0, tj1 */
            }
            flags = (fin != 3) | ((jok != 3) << 1) | ((vok != 3) << 3) | ((eq != 0) << 4) | ((long)(out != 0) << 5);
#endif
            for (; i < n; i++) {
                const double p0 = P0[i], p1 = P1[i], jerk = JJ[i], vel = VV[i];
                const double delta = p1 - p0;
                const double dist = fabs(delta);
                /* (x - x == 0) is isfinite(x); bitwise operators keep the loop free of branches */
                flags |= (long)(((p0 - p0 == 0.0) & (p1 - p1 == 0.0)) ^ 1)
                         | ((long)(((jerk - jerk == 0.0) & (jerk > 0.0)) ^ 1) << 1)
                         | ((long)((vel > 0.0) ^ 1) << 3) | ((long)(p1 == p0) << 4);
                const double tj_vel = sqrt(vel / jerk);
                const double d_vel = vel * (2.0 * tj_vel + 0.0);
                const int cruise = dist > d_vel * TOUCH;
                const double q = (dist - d_vel) / vel;
                const double tv = cruise ? q : 0.0;
                const double tj = cruise ? tj_vel : TF[i];
                const double t = tj * 4.0 + tv;
                T[i] = t;
                flags |= (long)((dist > 0.0) & ((((t > 0.0) & (t < INFINITY)) ^ 1) | (TF[i] < RANGE_TJ))) << 5;
                C[i] = (int8_t)(tv > 0.0);
                double *d = D + 7 * i;
                d[0] = tj; d[1] = 0.0; d[2] = tj; d[3] = tv; d[4] = tj; d[5] = 0.0; d[6] = tj;
                PJ[i] = copysign(jerk, delta);
            }
            bad_p = (int)(flags & 1); bad_j = (int)((flags >> 1) & 1); bad_v = (int)((flags >> 3) & 1);
            same = (int)((flags >> 4) & 1); range = (int)((flags >> 5) & 1);
        }
        else
        for (Py_ssize_t i = 0; i < n; i++) {
            const double p0 = P0[i * s0], p1 = P1[i * s1];
            const double delta = p1 - p0;
            const double dist = fabs(delta);
            const double jerk = JJ[i * sj], acc = AA[i * sa], vel = VV[i * sv];
            bad_p |= !(isfinite(p0) && isfinite(p1));
            bad_j |= !(isfinite(jerk) && jerk > 0.0);
            bad_a |= !(acc > 0.0);
            bad_v |= !(vel > 0.0);
            same |= p1 == p0;
            /* no cruise: the velocity peak follows from the distance */
            const double tj_acc = acc / jerk;
            const double d_acc = (2.0 * acc) * (tj_acc * tj_acc);
            const int acc_active = dist > d_acc * TOUCH;
            const double s = sqrt(tj_acc * tj_acc + (4.0 * dist) / acc);
            const double ta_free = (2.0 * (dist - d_acc)) / (acc * (s + 3.0 * tj_acc));
            double tj = acc_active ? tj_acc : TF[i * sf];
            double ta = acc_active ? ta_free : 0.0;
            /* velocity bound: cruise when the distance allows it */
            const double vj = vel * jerk;
            const int acc_at_vel = vj > (acc * acc) * TOUCH;
            const double tj_vel = acc_at_vel ? tj_acc : sqrt(vel / jerk);
            const double ta_vel0 = (vj - acc * acc) / (acc * jerk);
            const double ta_vel = acc_at_vel ? ta_vel0 : 0.0;
            const double d_vel = vel * (2.0 * tj_vel + ta_vel);
            const int cruise = dist > d_vel * TOUCH;
            const double q = (dist - d_vel) / vel;
            const double tv = cruise ? q : 0.0;
            tj = cruise ? tj_vel : tj;
            ta = cruise ? ta_vel : ta;
            const double t = (tj * 4.0 + 2.0 * ta) + tv;
            T[i] = t;
            range |= dist > 0.0 && (!(t > 0.0 && t < INFINITY) || TF[i * sf] < RANGE_TJ);
            C[i] = (int8_t)((tv > 0.0) + 2 * (ta > 0.0));
            double *d = D + 7 * i;
            d[0] = tj; d[1] = ta; d[2] = tj; d[3] = tv; d[4] = tj; d[5] = ta; d[6] = tj;
            PJ[i] = copysign(jerk, delta);
        }
        Py_END_ALLOW_THREADS
        result = PyLong_FromLong(bad_p | (bad_j << 1) | (bad_a << 2) | (bad_v << 3) | (same << 4) | (range << 5));
    }
done:
    for (k = 0; k < got; k++)
        PyBuffer_Release(&in[k].view);
    PyBuffer_Release(&tview);
    if (have_c)
        PyBuffer_Release(&cview);
    if (have_d)
        PyBuffer_Release(&dview);
    if (have_j)
        PyBuffer_Release(&jview);
    return result;
}

/* cbrt_arg(p0, p1, J, out) -> None: out = |p1 - p0| / (J * 2.0), the argument of the cube root,
 * by the operations of the numpy path (inputs as for rest_batch; out float64 of n values). */
static PyObject *cbrt_arg(PyObject *Py_UNUSED(self), PyObject *args)
{
    PyObject *o[4];
    if (!PyArg_UnpackTuple(args, "cbrt_arg", 4, 4, &o[0], &o[1], &o[2], &o[3]))
        return NULL;
    Py_buffer out;
    if (PyObject_GetBuffer(o[3], &out, PyBUF_C_CONTIGUOUS | PyBUF_WRITABLE | PyBUF_FORMAT) < 0)
        return NULL;
    if (out.itemsize != (Py_ssize_t)sizeof(double) || out.format == NULL || strcmp(out.format, "d") != 0) {
        PyErr_SetString(PyExc_ValueError, "out: expected a writable contiguous float64 buffer");
        PyBuffer_Release(&out);
        return NULL;
    }
    const Py_ssize_t n = out.len / (Py_ssize_t)sizeof(double);
    input_t in[3];
    const char *names[3] = {"p0", "p1", "J"};
    int k, got = 0;
    PyObject *result = NULL;
    for (k = 0; k < 3; k++) {
        if (get_input(o[k], n, &in[k], names[k]) < 0)
            goto done;
        got++;
    }
    {
        const double *P0 = in[0].data, *P1 = in[1].data, *JJ = in[2].data;
        const Py_ssize_t s0 = in[0].step, s1 = in[1].step, sj = in[2].step;
        double *X = (double *)out.buf;
        Py_BEGIN_ALLOW_THREADS
        if (s0 == 1 && s1 == 1 && sj == 1)
            for (Py_ssize_t i = 0; i < n; i++)
                X[i] = fabs(P1[i] - P0[i]) / (JJ[i] * 2.0);
        else
            for (Py_ssize_t i = 0; i < n; i++)
                X[i] = fabs(P1[i * s1] - P0[i * s0]) / (JJ[i * sj] * 2.0);
        Py_END_ALLOW_THREADS
    }
    Py_INCREF(Py_None);
    result = Py_None;
done:
    for (k = 0; k < got; k++)
        PyBuffer_Release(&in[k].view);
    PyBuffer_Release(&out);
    return result;
}

static PyMethodDef methods[] = {
    {"cbrt_arg", cbrt_arg, METH_VARARGS, "cbrt_arg(p0, p1, J, out): out = |p1 - p0| / (2 J)."},
    {"rest_batch", rest_batch, METH_VARARGS,
     "rest_batch(p0, p1, J, A, V, tj_free, final_time, code, durations, phase_jerk) -> flags: rest-to-rest profiles "
     "into the outputs."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_jerk_rest_c",
    "Compiled kernel of the rest-to-rest jerk-limited profiles (bit for bit the numpy path).", -1, methods,
    NULL, NULL, NULL, NULL,
};

PyMODINIT_FUNC PyInit__jerk_rest_c(void)
{
    return PyModule_Create(&module);
}
