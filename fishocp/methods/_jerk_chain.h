/* The extremal chain of the time-optimal jerk-limited profiles between arbitrary states, one row at
 * a time: the scalar twin of fishocp.methods.jerk_chain.time_optimal (the method is described
 * there and in fishocp.methods.jerk_families).  Plain C99, no Python: included by
 * _jerk_general_c.c, which adds the brake pre-phase and the Python binding.
 *
 * Every vectorised step of the numpy path becomes the scalar step of one row here, with the
 * same IEEE operations in the same order (no fused multiply-add: built with -ffp-contract=off;
 * sqrt and division are correctly rounded in both), numpy's NaN-propagating minimum/maximum
 * and the same selection rules.  The cube roots that bound an unbounded bracket come from the
 * C library instead of numpy's (they may differ in the last bits, which moves a bracket end,
 * not the root), so the two paths agree to rounding and in practice bit for bit
 * (tests/test_jerk_compiled.py compares them).  Only the branch a row selects is evaluated,
 * only the family polynomials it uses and only the checkpoints up to its root.
 */
#ifndef FISHOCP_JERK_CHAIN_H
#define FISHOCP_JERK_CHAIN_H

#include <math.h>
#include <stdint.h>
#include <string.h>

#define EPS 2.220446049250313e-16
#define MAX_STEPS 100
#define N_SLOTS 12
enum { NONE = 0, ACC0 = 1, ACC1 = 2, ACC01 = 3, CRUISE = 4 };

/* numpy's minimum/maximum: a NaN in either argument is the result */
static inline double npmax(double a, double b) { return (a != a) ? a : (b != b) ? b : (a >= b ? a : b); }
static inline double npmin(double a, double b) { return (a != a) ? a : (b != b) ? b : (a <= b ? a : b); }
static inline double fin_abs(double x) { return isfinite(x) ? fabs(x) : 0.0; }

/* ------------------------------------------------------------------------------------------ frame */
typedef struct {
    double s, pd, v0, a0, vf, af, J, vM, vm, aM, am, c0, cf, dc, tolv, tola;
    int rev, have; /* have: bit fam set once the polynomial of family fam is computed */
    /* family polynomials (jerk_families.Frame.poly_*) */
    double qc, qd, qe;             /* none: tau^4 + qc tau^2 + qd tau + qe */
    double b0, k0c, k0d, k0e;      /* acc0: monic quartic in a2 */
    double b1, k1c, k1d, k1e;      /* acc1: monic quartic in a1 */
    double m2, m1, m0;             /* acc01: quadratic in w */
} frame_t;

static void frame_build(frame_t *f, double s, double pd, double v0, double a0, double vf, double af, double J,
                        double vmax, double vmin, double amax, double amin)
{
    double vM, vm, aM, am;
    if (s < 0) {
        pd = -pd; v0 = -v0; a0 = -a0; vf = -vf; af = -af;
        vM = -vmin; vm = -vmax; aM = -amin; am = -amax;
    } else {
        vM = vmax; vm = vmin; aM = amax; am = amin;
    }
    double c0 = v0 - a0 * a0 / (2.0 * J);
    double cf = vf - af * af / (2.0 * J);
    if (fabs(cf - c0) <= 16.0 * EPS * (fabs(v0) + fabs(vf) + (a0 * a0 + af * af) / (2.0 * J)))
        cf = c0;
    int rev = cf < c0;
    if (rev) {
        double t;
        t = v0; v0 = vf; vf = t;
        t = a0; a0 = -af; af = -t;
        t = aM; aM = -am; am = -t;
        t = c0; c0 = cf; cf = t;
    }
    f->s = s; f->pd = pd; f->v0 = v0; f->a0 = a0; f->vf = vf; f->af = af; f->J = J;
    f->vM = vM; f->vm = vm; f->aM = aM; f->am = am; f->c0 = c0; f->cf = cf; f->rev = rev;
    f->tolv = 1e-12 * (fabs(v0) + fabs(vf) + fin_abs(vM) + fin_abs(vm)) + 1e-300;
    f->tola = 1e-12 * (fabs(a0) + fabs(af) + fin_abs(aM) + fin_abs(am)) + 1e-300;
    f->dc = cf - c0;
    f->have = 0;
}

/* The polynomial of family fam (jerk_families.Frame.poly_*), computed on first use. */
static void frame_poly(frame_t *f, int fam)
{
    if (f->have & (1 << fam))
        return;
    f->have |= 1 << fam;
    const double J = f->J, pd = f->pd, v0 = f->v0, a0 = f->a0, vf = f->vf, af = f->af, aM = f->aM, am = f->am;
    const double c0 = f->c0, cf = f->cf, dc = f->dc;
    const double a02 = a0 * a0, af2 = af * af;
    switch (fam) {
    case NONE: {
        double K = 3.0 * J * J * pd + 3.0 * J * (a0 * v0 - af * vf) - a0 * a0 * a0 + af * af * af;
        double r = dc / J;
        f->qc = 4.0 * (c0 + cf) / J;
        f->qd = -4.0 * K / (3.0 * J * J * J);
        f->qe = -(r * r);
        break;
    }
    case ACC0: {
        double C0 = (-24.0 * J * J * aM * pd - 12.0 * J * J * (v0 * v0 - vf * vf)
                     + 12.0 * J * (a02 * v0 - 2.0 * a0 * aM * v0 + aM * aM * (v0 + vf) + 2.0 * aM * af * vf - af2 * vf)
                     - 3.0 * a02 * a02 + 8.0 * a02 * a0 * aM - 6.0 * a02 * aM * aM - 6.0 * aM * aM * af2
                     - 8.0 * aM * af2 * af + 3.0 * af2 * af2);
        f->b0 = -2.0 * aM;
        f->k0c = 2.0 * J * cf + aM * aM;
        f->k0d = -4.0 * aM * J * cf;
        f->k0e = C0 / 12.0;
        break;
    }
    case ACC1: {
        double C1 = (-24.0 * J * J * am * pd - 12.0 * J * J * (v0 * v0 - vf * vf)
                     + 12.0 * J * (a02 * v0 - 2.0 * a0 * am * v0 - af2 * vf + 2.0 * af * am * vf - am * am * (v0 + vf))
                     - 3.0 * a02 * a02 + 8.0 * a02 * a0 * am + 6.0 * a02 * am * am + 3.0 * af2 * af2
                     - 8.0 * af2 * af * am + 6.0 * af2 * am * am);
        f->b1 = -2.0 * am;
        f->k1c = 2.0 * J * c0 + am * am;
        f->k1d = -4.0 * am * J * c0;
        f->k1e = -C1 / 12.0;
        break;
    }
    case ACC01: {
        double A = -12.0 * J * J * (aM - am);
        double B = 12.0 * J * aM * am * (aM - am);
        double C = (-24.0 * J * J * aM * am * pd + 12.0 * J * J * (aM * vf * vf - am * v0 * v0)
                    + 12.0 * J * (a02 * am * v0 - 2.0 * a0 * aM * am * v0 + aM * aM * am * v0
                                  - aM * af2 * vf + 2.0 * aM * af * am * vf - aM * am * am * vf)
                    - 3.0 * a02 * a02 * am + 8.0 * a02 * a0 * aM * am - 6.0 * a02 * aM * aM * am
                    + 3.0 * aM * af2 * af2 - 8.0 * aM * af2 * af * am + 6.0 * aM * af2 * am * am);
        f->m2 = -A;
        f->m1 = -B;
        f->m0 = -C;
        break;
    }
    default:
        break;
    }
}

/* ------------------------------------------------------------------------------------------ phases */
static double endpos(const double *t, double v0, double a0, double J)
{
    const double t1 = t[0], t2 = t[1], t3 = t[2], t4 = t[3], t5 = t[4], t6 = t[5], t7 = t[6];
    double p = t1 * (v0 + t1 * (0.5 * a0 + J * t1 / 6.0));
    double v = v0 + t1 * (a0 + 0.5 * J * t1);
    double a = a0 + J * t1;
    p = p + t2 * (v + 0.5 * a * t2);
    v = v + a * t2;
    p = p + t3 * (v + t3 * (0.5 * a - J * t3 / 6.0));
    v = v + t3 * (a - 0.5 * J * t3);
    a = a - J * t3;
    p = p + t4 * (v + 0.5 * a * t4);
    v = v + a * t4;
    p = p + t5 * (v + t5 * (0.5 * a - J * t5 / 6.0));
    v = v + t5 * (a - 0.5 * J * t5);
    a = a - J * t5;
    p = p + t6 * (v + 0.5 * a * t6);
    v = v + a * t6;
    return p + t7 * (v + t7 * (0.5 * a + J * t7 / 6.0));
}

static void durations_none(const frame_t *f, double tau, double *t)
{
    const double J = f->J;
    double s = (f->dc == 0.0) ? 0.0 : f->dc / tau;
    int flat = tau == 0.0;
    double a1 = flat ? f->af : 0.5 * (s + J * tau);
    double a2 = flat ? f->af : 0.5 * (s - J * tau);
    int cross = (a1 > 0.0) && (a2 < 0.0);
    t[0] = (a1 - f->a0) / J; t[1] = 0.0; t[2] = cross ? a1 / J : tau; t[3] = 0.0;
    t[4] = cross ? -a2 / J : 0.0; t[5] = 0.0; t[6] = (f->af - a2) / J;
}

static void durations_acc0(const frame_t *f, double x, double *t)
{
    const double J = f->J, aM = f->aM;
    double w = f->cf + x * x / J;
    int cross = x < 0.0;
    t[0] = (aM - f->a0) / J + 0.0; t[1] = (w - f->c0 - aM * aM / J) / aM;
    t[2] = cross ? aM / J : (aM - x) / J; t[3] = 0.0;
    t[4] = cross ? -x / J : 0.0; t[5] = 0.0; t[6] = (f->af - x) / J;
}

static void durations_acc1(const frame_t *f, double x, double *t)
{
    const double J = f->J, am = f->am;
    double w = f->c0 + x * x / J;
    int cross = x > 0.0;
    t[0] = (x - f->a0) / J; t[1] = 0.0; t[2] = cross ? x / J : (x - am) / J; t[3] = 0.0;
    t[4] = cross ? -am / J : 0.0; t[5] = (w - f->cf - am * am / J) / (-am); t[6] = (f->af - am) / J + 0.0;
}

static void durations_acc01(const frame_t *f, double w, double *t)
{
    const double J = f->J, aM = f->aM, am = f->am;
    t[0] = (aM - f->a0) / J + 0.0; t[1] = (w - f->c0 - aM * aM / J) / aM; t[2] = aM / J + 0.0; t[3] = 0.0;
    t[4] = -am / J + 0.0; t[5] = (w - f->cf - am * am / J) / (-am); t[6] = (f->af - am) / J + 0.0;
}

static void durations_cruise(const frame_t *f, double *t)
{
    const double J = f->J, aM = f->aM, am = f->am, vM = f->vM;
    const double touch = 1.0 + 16.0 * EPS;
    double a1n = sqrt(J * (vM - f->c0));
    int acc0 = a1n > aM * touch;
    double a1 = acc0 ? aM : a1n;
    double t2 = acc0 ? (vM - f->c0 - aM * aM / J) / aM : 0.0;
    double a2n = -sqrt(J * (vM - f->cf));
    int acc1 = a2n < am * touch;
    double a2 = acc1 ? am : a2n;
    double t6 = acc1 ? (vM - f->cf - am * am / J) / (-am) : 0.0;
    t[0] = (a1 - f->a0) / J; t[1] = t2; t[2] = a1 / J; t[3] = 0.0; t[4] = -a2 / J; t[5] = t6; t[6] = (f->af - a2) / J;
    double p = endpos(t, f->v0, f->a0, J);
    t[3] = (f->pd - p) / vM;
}

static void durations_family(const frame_t *f, int fam, double x, double *t)
{
    switch (fam) {
    case NONE: durations_none(f, x, t); break;
    case ACC0: durations_acc0(f, x, t); break;
    case ACC1: durations_acc1(f, x, t); break;
    case ACC01: durations_acc01(f, x, t); break;
    default: break;
    }
}

/* ------------------------------------------------------------------------------------------ chain */
typedef struct {
    double Rb, up_lo, up_hi, low_lo, low_hi, w2, wsat;
    int has_upper, has_lower, has_p2, has_cruise, has_last;
} chain_t;

static void chain_build(const frame_t *f, chain_t *ch)
{
    const double J = f->J, a0 = f->a0, af = f->af, aM = f->aM, am = f->am, vM = f->vM, vm = f->vm;
    const double c0 = f->c0, cf = f->cf, dc = f->dc, tolv = f->tolv, tola = f->tola;
    int dead = (a0 < 0.0) && (c0 < vm - tolv);
    ch->Rb = sqrt(npmax(aM * aM - J * dc, 0.0));
    double g = a0 * a0 - J * dc;
    int gap = (a0 > 0.0) && (g > 16.0 * EPS * (a0 * a0 + J * (fabs(f->v0) + fabs(f->vf)) + af * af));
    double rg = gap ? sqrt(npmax(g, 0.0)) : 0.0;
    double S = sqrt(J * (vM - cf));
    int restrict_ = ((af > 0.0) && (cf < vm - tolv)) || ((a0 > 0.0) && (c0 + a0 * a0 / J > vM + tolv));
    double a2_end = npmax(am, -S);
    if (restrict_)
        a2_end = npmax(a2_end, 0.0);
    dead = dead || (af < a2_end - tola);
    int split = gap && (af >= rg);
    double up_lo = npmax(rg, a2_end);
    ch->has_upper = split && (up_lo <= af + tola) && !dead;
    ch->up_lo = npmin(up_lo, af);
    ch->up_hi = af;
    double low_hi = split ? -rg : (gap ? npmin(af, -rg) : af);
    ch->has_lower = (a2_end <= low_hi + tola) && !dead;
    ch->low_lo = npmin(a2_end, low_hi);
    ch->low_hi = low_hi;
    double ap = npmax(a0, 0.0);
    ch->w2 = npmax(cf + am * am / J, c0 + ap * ap / J);
    ch->has_p2 = (am > -S) && !restrict_ && !dead && (ch->w2 <= vM);
    ch->has_cruise = isfinite(vM) && !restrict_ && !dead;
    ch->has_last = ch->has_lower || ch->has_p2 || ch->has_cruise;
    ch->wsat = c0 + aM * aM / J;
}

/* roots x_lo <= x_hi of x^2 + b x + c (NaN when complex), without cancellation */
static void quad_roots(double b, double c, double *lo, double *hi)
{
    double disc = b * b - 4.0 * c;
    double q = -0.5 * (b + copysign(sqrt(disc), b));
    double r2 = c / q;
    *lo = npmin(q, r2);
    *hi = npmax(q, r2);
}

static double sign_phase1(frame_t *f, const chain_t *ch, double a2)
{
    if (a2 == -INFINITY)
        return INFINITY;
    const double J = f->J;
    if (fabs(a2) >= ch->Rb) {
        frame_poly(f, ACC0);
        return (((a2 + f->b0) * a2 + f->k0c) * a2 + f->k0d) * a2 + f->k0e;
    }
    frame_poly(f, NONE);
    double a1 = sqrt(a2 * a2 + J * f->dc);
    double tau = (a2 > 0.0) ? f->dc / (a1 + a2) : (a1 - a2) / J;
    double r = (tau * tau + f->qc) * tau + f->qd;
    return r + ((f->qe == 0.0) ? 0.0 : f->qe / tau);
}

static double sign_phase2(frame_t *f, const chain_t *ch, double w)
{
    if (w == INFINITY)
        return INFINITY;
    if (w >= ch->wsat) {
        frame_poly(f, ACC01);
        return (f->m2 * w + f->m1) * w + f->m0;
    }
    frame_poly(f, ACC1);
    double x = sqrt(f->J * (w - f->c0));
    return (((x + f->b1) * x + f->k1c) * x + f->k1d) * x + f->k1e;
}

typedef struct {
    double coord[N_SLOTS];
    int exists, has_iv, p2, cr;
    double lo, hi;
    int have_xh, have_a2c;
    double xh, a2c;
} checkpoints_t;

/* Component comp of the chain (jerk_chain._checkpoints): whether it exists and what its checkpoints
 * depend on.  The coordinates and validity of the checkpoints follow on demand (slot_valid), their
 * signs too (slot_sign), in the order of the curve, as far as the root. */
static void checkpoints(const chain_t *ch, int comp, checkpoints_t *cp)
{
    int exists, has_iv, last;
    double lo, hi;
    if (comp == 1) {
        int up = ch->has_upper;
        has_iv = up ? 1 : ch->has_lower;
        lo = up ? ch->up_lo : ch->low_lo;
        hi = up ? ch->up_hi : ch->low_hi;
        exists = up || ch->has_last;
        last = !up;
    } else {
        exists = ch->has_upper && ch->has_last;
        has_iv = ch->has_lower;
        lo = ch->low_lo;
        hi = ch->low_hi;
        last = ch->has_upper;
    }
    cp->exists = exists;
    cp->has_iv = has_iv && exists;
    cp->lo = lo;
    cp->hi = hi;
    cp->p2 = last && exists && ch->has_p2;
    cp->cr = last && exists && ch->has_cruise;
    cp->have_xh = cp->have_a2c = 0;
}

/* Coordinate (into cp->coord[k]) and validity of checkpoint k.  Slots 0-6 are in phase 1
 * (coordinate a2, falling), 7-9 in phase 2 (w, rising), 10 is the start of the cruise (when it
 * starts the component) and 11 the cruise itself. */
static int slot_valid(frame_t *f, const chain_t *ch, checkpoints_t *cp, int k)
{
    const double lo = cp->lo, hi = cp->hi, Rb = ch->Rb, vM = f->vM;
    const int has_iv = cp->has_iv;
    double *c = cp->coord;
    if (k <= 6 && !has_iv)
        return 0;
    if ((k == 1 || k == 5) && !cp->have_xh) {
        /* local maximum of the acc0 polynomial along the curve: larger root of 2x^2 - aM x + 2 J cf */
        double xl;
        quad_roots(-0.5 * f->aM, f->J * f->cf, &xl, &cp->xh);
        cp->have_xh = 1;
    }
#define INSIDE(x) ((lo < (x)) && ((x) < hi))
    switch (k) {
    case 0: c[0] = hi; return 1;
    case 1: c[1] = cp->xh; return INSIDE(cp->xh) && (cp->xh > Rb);
    case 2: c[2] = Rb; return INSIDE(Rb);
    case 3:
        if (!cp->have_a2c) {
            /* local maximum of the none polynomial: smaller root u of 3u^2 + qc u - qe (u = tau^2), in
             * the product form (no cancellation) */
            frame_poly(f, NONE);
            double ulo, uhi;
            quad_roots(f->qc / 3.0, -f->qe / 3.0, &ulo, &uhi);
            ulo = (uhi > 0.0) ? (-f->qe / 3.0) / uhi : NAN;
            double tc = sqrt(ulo);
            cp->a2c = 0.5 * (f->dc / tc - f->J * tc);
            cp->have_a2c = 1;
        }
        c[3] = cp->a2c;
        return INSIDE(cp->a2c) && (fabs(cp->a2c) < Rb);
    case 4: c[4] = -Rb; return INSIDE(-Rb);
    case 5: c[5] = cp->xh; return INSIDE(cp->xh) && (cp->xh < -Rb);
    case 6: c[6] = lo; return lo < hi;
    case 7: c[7] = ch->w2; return cp->p2 && !has_iv;
    case 8: c[8] = ch->wsat; return cp->p2 && (ch->w2 < ch->wsat) && (ch->wsat < vM);
    case 9: c[9] = vM; return cp->p2 && (ch->w2 < vM);
    case 10: c[10] = vM; return cp->cr && !has_iv && !cp->p2;
    default: c[11] = vM; return cp->cr;
    }
#undef INSIDE
}

/* A number with the sign of P - pd at checkpoint k (jerk_chain._sign_phase1/2 and the cruise start). */
static double slot_sign(frame_t *f, const chain_t *ch, const checkpoints_t *cp, int k)
{
    if (k < 7)
        return sign_phase1(f, ch, cp->coord[k]);
    if (k < 10)
        return sign_phase2(f, ch, cp->coord[k]);
    if (k == 10) {
        double t[7];
        durations_cruise(f, t);
        t[3] = 0.0;
        return endpos(t, f->v0, f->a0, f->J) - f->pd;
    }
    return INFINITY;
}

/* P_c - pd (m) at the first valid checkpoint first, whose sign is sign, and (in tol) the rounding
 * tolerance of that difference (jerk_chain._start_residual). */
static double start_residual(const frame_t *f, const chain_t *ch, const checkpoints_t *cp, int first, double sign,
                             double *tol)
{
    const double J = f->J, aM = f->aM, am = fabs(f->am), x = cp->coord[first];
    double scale;
    if (first >= 10)
        scale = 1.0;
    else if (first >= 7 && x >= ch->wsat)
        scale = 1.0 / (24.0 * J * J * aM * am);
    else if (first >= 7)
        scale = 1.0 / (2.0 * J * J * am);
    else if (fabs(x) >= ch->Rb)
        scale = 1.0 / (2.0 * J * J * aM);
    else
        scale = 0.25 * J;
    const double r = sign * scale;
    const double a0 = f->a0, af = f->af;
    double ts = (fabs(a0) + fabs(af)) / J + sqrt(fabs(f->vf - f->v0) / J);
    *tol = 1e-14 * (fabs(f->pd) + (fabs(f->v0) + fabs(f->vf)) * ts + (a0 * a0 + af * af) * ts * ts / J
                    + J * ts * ts * ts);
    return r;
}

/* ------------------------------------------------------------------------------------------ root */
static inline double poly4(const double *c, double x)
{
    return (((c[4] * x + c[3]) * x + c[2]) * x + c[1]) * x + c[0];
}

static inline double dpoly4(const double *c, double x)
{
    return ((4.0 * c[4] * x + 3.0 * c[3]) * x + 2.0 * c[2]) * x + c[1];
}

/* Root in [xa, xb] where pa, pb differ in sign (jerk_roots._bracketed_root): Newton steps that stay
 * inside the shrinking bracket, bisection otherwise, at most MAX_STEPS steps. */
static double bracketed_root(const double *c, double xa, double xb, double pa, double pb)
{
    double x = (pa == 0.0) ? xa : (pb == 0.0) ? xb : 0.5 * (xa + xb);
    double secant = xa - pa * (xb - xa) / (pb - pa);
    if ((pa != 0.0) && (pb != 0.0) && (secant > xa) && (secant < xb))
        x = secant;
    if (!((pa != 0.0) && (pb != 0.0)))
        return x;
    const int neg_a = pa < 0.0;
    double lo = xa, hi = xb;
    for (int it = 0; it < MAX_STEPS; it++) {
        double p = poly4(c, x);
        double dp = dpoly4(c, x);
        int left = (p < 0.0) == neg_a;
        if (left)
            lo = x;
        else
            hi = x;
        double step = p / dp;
        double xn = x - step;
        int inside = (xn >= lo) && (xn <= hi);
        double tiny = 4.0 * EPS * npmax(fabs(lo), fabs(hi));
        int done = (p == 0.0) || (inside && (fabs(step) <= tiny)) || (hi - lo <= tiny);
        if (done) {
            if (inside && (p != 0.0))
                x = xn;
            break;
        }
        x = (inside && (xn > lo) && (xn < hi)) ? xn : 0.5 * (lo + hi);
    }
    return x;
}

static double fujiwara(double c3, double c2, double c1, double c0)
{
    double m = npmax(fabs(c3), sqrt(fabs(c2)));
    m = npmax(m, cbrt(fabs(c1)));
    m = npmax(m, sqrt(sqrt(fabs(0.5 * c0))));
    m = npmax(m, 1e-300);
    return 2.0 * m;
}

/* (P - pd) / polynomial of each family at its root x (jerk_chain._scale) */
static double family_scale(const frame_t *f, int fam, double x, int cubic)
{
    const double J = f->J;
    if (cubic)
        return 0.25 * J;
    switch (fam) {
    case NONE: return 0.25 * J / x;
    case ACC0: return 0.5 / (J * J * f->aM);
    case ACC1: return 0.5 / (J * J * fabs(f->am));
    case ACC01: return 1.0 / (24.0 * J * J * f->aM * fabs(f->am));
    default: return 1.0;
    }
}

/* Two Newton steps on the exactly integrated end position; kept where the phases stay >= 0. */
static void polish(const frame_t *f, int fam, double x, const double *c, int cubic, double *t)
{
    double slope = dpoly4(c, x) * family_scale(f, fam, x, cubic);
    double tn[7];
    for (int it = 0; it < 2; it++) {
        double r = endpos(t, f->v0, f->a0, f->J) - f->pd;
        double xn = x - r / slope;
        int ok = isfinite(xn) && (slope != 0.0) && ((fam != NONE) || (xn > 0.0));
        if (!ok)
            xn = x;
        durations_family(f, fam, xn, tn);
        double T = tn[0], m = tn[0];
        int nan = tn[0] != tn[0];
        for (int k = 1; k < 7; k++) {
            T = T + tn[k];
            nan |= tn[k] != tn[k];
            m = (tn[k] < m) ? tn[k] : m;
        }
        if (ok && !nan && (m >= -1e-12 * T)) {
            x = xn;
            memcpy(t, tn, sizeof tn);
        }
    }
}

/* The phases (frame order) of the root in the bracket (prev, k) (jerk_chain._solve_brackets). */
static int solve_bracket(frame_t *f, const chain_t *ch, const checkpoints_t *cp, int k, int prev, double *t)
{
    const double J = f->J, Rb = ch->Rb;
    double xk = cp->coord[k];
    double xp = (prev >= 0) ? cp->coord[prev] : xk;
    int phase2 = (k >= 7) && (k <= 9);
    if (phase2 && prev <= 6)
        xp = ch->w2;
    int fam = (k >= 10) ? CRUISE
              : phase2 ? ((xp >= ch->wsat) ? ACC01 : ACC1)
                       : (((xk >= Rb) || (xp <= -Rb)) ? ACC0 : NONE);
    if (fam != CRUISE)
        frame_poly(f, fam);
    int cubic = (fam == NONE) && (f->qe == 0.0);
    double c[5];
    switch (fam) {
    case NONE:
        if (cubic) {
            c[4] = 0.0; c[3] = 1.0; c[2] = 0.0; c[1] = f->qc; c[0] = f->qd;
        } else {
            c[4] = 1.0; c[3] = 0.0; c[2] = f->qc; c[1] = f->qd; c[0] = f->qe;
        }
        break;
    case ACC0: c[4] = 1.0; c[3] = f->b0; c[2] = f->k0c; c[1] = f->k0d; c[0] = f->k0e; break;
    case ACC1: c[4] = 1.0; c[3] = f->b1; c[2] = f->k1c; c[1] = f->k1d; c[0] = f->k1e; break;
    case ACC01: c[4] = 0.0; c[3] = 0.0; c[2] = f->m2; c[1] = f->m1; c[0] = f->m0; break;
    default: c[4] = 1.0; c[3] = 0.0; c[2] = 0.0; c[1] = 0.0; c[0] = 0.0; break;
    }
    double ua = xp, ub = xk;  /* chain-earlier and chain-later ends in the family's own coordinate */
    if (fam == NONE) {
        ua = (xp > 0.0) ? f->dc / (sqrt(xp * xp + J * f->dc) + xp) : (sqrt(xp * xp + J * f->dc) - xp) / J;
        ub = (xk > 0.0) ? f->dc / (sqrt(xk * xk + J * f->dc) + xk) : (sqrt(xk * xk + J * f->dc) - xk) / J;
    } else if (fam == ACC1) {
        ua = sqrt(J * (xp - f->c0));
        ub = sqrt(J * (xk - f->c0));
    }
    const int at_start = prev < 0;
    if (fam == CRUISE) {
        durations_cruise(f, t);
        t[3] = npmax(t[3], 0.0);
        return fam;
    }
    if (at_start) {
        durations_family(f, fam, ua, t);
        return fam;
    }
    if (!isfinite(ub)) {  /* an infinite later end: a bound on the roots (the polynomial is positive beyond) */
        double bound;
        if (fam == ACC01)
            bound = 2.0 * npmax(fabs(c[1] / c[2]), sqrt(fabs(c[0] / c[2])));
        else if (cubic)
            bound = 2.0 * npmax(sqrt(fabs(c[1])), cbrt(fabs(0.5 * c[0])));
        else
            bound = fujiwara(c[3], c[2], c[1], c[0]);
        ub = (fam == ACC0) ? -bound : bound;
    }
    double pa = poly4(c, ua), pb = poly4(c, ub);
    double xa = ua, xb = ub, fa = pa, fb = pb;
    if (ua > ub) {
        xa = ub; xb = ua; fa = pb; fb = pa;
    }
    double root = bracketed_root(c, xa, xb, fa, fb);
    durations_family(f, fam, root, t);
    polish(f, fam, root, c, cubic, t);
    return fam;
}

/* ------------------------------------------------------------------------------------------ driver */
/* A target on one arc of jerk +-J from the start (jerk_chain._single_arc): returns 1 and fills T, sign. */
static int single_arc(double pd, double v0, double a0, double vf, double af, double J, double vmax, double vmin,
                      double pscale, double *t_arc, double *sign)
{
    double s = (af >= a0) ? 1.0 : -1.0;
    double j = s * J;
    double t = (af - a0) / j;
    double v = v0 + t * (a0 + 0.5 * j * t);
    double p = t * (v0 + t * (0.5 * a0 + j * t / 6.0));
    double vs = fabs(v0) + fabs(vf) + fabs(a0) * t + J * t * t;
    int on = (t > 0.0) && (fabs(v - vf) <= 1e-13 * vs) && (fabs(p - pd) <= 1e-13 * (fabs(pd) + pscale + vs * t));
    double vext = (a0 * af < 0.0) ? v0 - a0 * a0 / (2.0 * j) : v0;
    on = on && (vext <= vmax) && (vext >= vmin);
    *t_arc = t;
    *sign = s;
    return on;
}

typedef struct {
    double T, sign, d[7];
    int8_t family;
} row_out_t;

/* Search component comp of frame f: 1 if a root was found (kept in out when earlier). */
static int search(frame_t *f, const chain_t *ch, int comp, row_out_t *out)
{
    checkpoints_t cp;
    checkpoints(ch, comp, &cp);
    if (!cp.exists)
        return 0;
    /* the frame's curve rises from the component's single reachable position P_c: it can reach the
     * target only if the target is not below P_c (or level with it, to rounding) */
    int first = 0;
    while (first < N_SLOTS && !slot_valid(f, ch, &cp, first))
        first++;
    if (first == N_SLOTS)
        return 0;
    double tol, sign = slot_sign(f, ch, &cp, first);
    if (!(start_residual(f, ch, &cp, first, sign, &tol) <= tol))
        return 0;
    /* the first valid checkpoint with P - pd >= 0 and the valid one before it bracket the root */
    int k = first, prev = -1;
    while (!(sign >= 0.0)) {
        prev = k++;
        while (k < N_SLOTS && !slot_valid(f, ch, &cp, k))
            k++;
        if (k == N_SLOTS)
            return 0;
        sign = slot_sign(f, ch, &cp, k);
    }
    double t[7], d[7];
    int fam = solve_bracket(f, ch, &cp, k, prev, t);
    for (int i = 0; i < 7; i++)
        d[i] = npmax(t[f->rev ? 6 - i : i], 0.0);
    double T = d[0];
    for (int i = 1; i < 7; i++)
        T = T + d[i];
    if (T < out->T) {  /* another frame's component may already hold an earlier root */
        out->T = T;
        memcpy(out->d, d, sizeof d);
        out->sign = f->s;
        out->family = (int8_t)fam;
    }
    return 1;
}

static void time_optimal_row(const double *in, row_out_t *out)
{
    const double pd = in[0], v0 = in[1], a0 = in[2], vf = in[3], af = in[4], J = in[5];
    const double vmax = in[6], vmin = in[7], amax = in[8], amin = in[9], pscale = in[10];
    out->T = INFINITY;
    out->sign = 1.0;
    memset(out->d, 0, sizeof out->d);
    out->family = -1;
    double t1, s1;
    if (single_arc(pd, v0, a0, vf, af, J, vmax, vmin, pscale, &t1, &s1)) {
        out->T = t1;
        out->sign = s1;
        out->d[0] = t1;
        out->family = NONE;
        return;
    }
    frame_t fr[2];
    chain_t ch[2];
    frame_build(&fr[0], 1.0, pd, v0, a0, vf, af, J, vmax, vmin, amax, amin);
    frame_build(&fr[1], -1.0, pd, v0, a0, vf, af, J, vmax, vmin, amax, amin);
    chain_build(&fr[0], &ch[0]);
    int built = 0; /* the -1 frame's chain, built on first use */
    for (int comp = 1; comp <= 2; comp++) {
        int found = search(&fr[0], &ch[0], comp, out);
        /* a row whose root the +1 frame found needs the -1 frame only if that frame has an extra
         * first component (a single reachable point the +1 frame lacks; it needs a0 > 0 there) */
        if (comp == 1 && found && !(fr[1].a0 > 0.0))
            return;
        if (!built) {
            chain_build(&fr[1], &ch[1]);
            built = 1;
        }
        if (!(comp == 1 && found && !ch[1].has_upper))
            found |= search(&fr[1], &ch[1], comp, out);
        if (found)
            return;
    }
}

#endif
