"""C source of the compiled interval interpreter that runs `Tape` programs over batches of boxes (`ctape.py`).

One function, `certroa_tape_run`, executes a program (arrays `op, a, b, o, k`: opcode, operand slots, output slot,
constant) over `m` boxes, in blocks of `BLOCK` boxes: each instruction is one loop over the block's lanes, so the
compiler vectorises the arithmetic (the lanes of a block are independent boxes; no lane reads another's slot).
Slots hold `[lo, hi]` per lane.  The rules are those of `certroa.systems.interval` (its docstring):

* after every correctly rounded IEEE operation (`+ - * /`, sqrt) the result moves outward by one step to the
  neighbouring double, computed branch-free as `x + max(eta, phi |x|)` with `phi = 2^-53 (1 + 2^-52)`,
  `eta = 2^-1074` (Rump, Zimmermann, Boldo & Melquiond, *Computing predecessor and successor in rounding to
  nearest*, BIT 49, 2009: the result is `succ(x)`, or `succ(succ(x))` in rare cases, never below `succ(x)`);
  `+inf` as a lower bound becomes `DBL_MAX` and `-inf` as an upper bound `-DBL_MAX` (an overflowed bound), so a
  lower bound is never `+inf` and an upper bound never `-inf`, and no `inf - inf` can occur;
* libm results (sin, cos, exp, log, tanh, atan, pow) move `LIBM_ULPS` = 4 steps (glibc documents at most 1-2
  ulps for these on x86_64) and are clamped to the function's range;
* add / sub on endpoints; mul: the four endpoint products (`0 * inf := 0`), min / max; by a point constant k the
  two products that matter; division by a non-zero constant one correctly rounded quotient, by an interval the
  product with `[dn(1/d), up(1/c)]` (`[-inf, inf]` when it holds 0, as `Interval.reciprocal`);
* sq, sqrt, exp, log (a box that leaves the domain, sqrt's `lo < 0` or log's `lo <= 0`, gets no bound:
  every output of its lane is `[-inf, inf]`, as `Interval.sqrt` / `Interval.log` give NaN), tanh, atan, fabs,
  sign, integer powers;
  sin / cos from the endpoint values, raised to +-1 where the pad-widened interval holds a peak / trough (the
  test of `Interval._periodic`); `SINCOS` computes both for one argument (one `sincos` per endpoint).

Inputs are sanitised (a NaN endpoint becomes infinite) and a NaN output becomes `[-inf, inf]`.  The source is
compiled with `-fno-fast-math -ffp-contract=off` (no reassociation, no fused multiply-add: every operation is the
IEEE operation the rounding assumes); `-fno-trapping-math` only lets the compiler turn the selects into vector
blends.  `certroa_round` exposes the rounding steps for the tests.
"""

from __future__ import annotations

OPS = ("IN", "OUT", "CONST", "ASSIGN", "ADD", "SUB", "MUL", "KMUL", "KADD", "KSUBL", "KSUBR", "KDIV", "DIV",
       "RECIP", "NEG", "TWICE", "SQ", "SQRT", "EXP", "LOG", "TANH", "ATAN", "FABS", "SIGN", "POWI", "SIN", "COS",
       "SINCOS")
OPCODE = {name: k for k, name in enumerate(OPS)}
BLOCK = 32
LIBM_ULPS = 4

_ENUM = ", ".join(f"I_{name} = {k}" for k, name in enumerate(OPS))

SOURCE = r"""
#define _GNU_SOURCE
#include <math.h>
#include <float.h>
#include <stdint.h>

#define BLOCK @BLOCK@
#define LIBM_ULPS @LIBM_ULPS@
#define PHI (0x1p-53 + 0x1p-105)
#define ETA DBL_TRUE_MIN
enum { @ENUM@ };

static inline double mn(double a, double b) { return a < b ? a : b; }
static inline double mx(double a, double b) { return a > b ? a : b; }
static inline double up1(double x) { double s = x + mx(ETA, PHI * fabs(x)); return x == -INFINITY ? -DBL_MAX : s; }
static inline double dn1(double x) { double s = x - mx(ETA, PHI * fabs(x)); return x == INFINITY ? DBL_MAX : s; }
static inline double upk(double x) { for (int i = 0; i < LIBM_ULPS; ++i) x = up1(x); return x; }
static inline double dnk(double x) { for (int i = 0; i < LIBM_ULPS; ++i) x = dn1(x); return x; }
static inline double nz(double x) { return x != x ? 0.0 : x; }   /* 0 * inf := 0, as Interval.__mul__ */

/* range of sin (is_cos = 0) or cos over [a, b] from the endpoint values fa, fb */
static inline void periodic(double a, double b, double fa, double fb, int is_cos, double *lo, double *hi) {
    const double two_pi = 2.0 * M_PI;
    double peak = is_cos ? 0.0 : 0.5 * M_PI, trough = is_cos ? M_PI : -0.5 * M_PI;
    double big = mx(fabs(a), fabs(b));
    double pad = 8.0 * (up1(big) - big) + 1e-15;                       /* >= 8 np.spacing(big) + 1e-15 */
    double kp = ceil((a - pad - peak) / two_pi), kt = ceil((a - pad - trough) / two_pi);
    int wide = !((b - a) < two_pi);                                     /* also for infinite / NaN ends */
    int has_peak = wide || peak + two_pi * kp <= b + pad, has_trough = wide || trough + two_pi * kt <= b + pad;
    *hi = has_peak ? 1.0 : mn(upk(mx(fa, fb)), 1.0);
    *lo = has_trough ? -1.0 : mx(dnk(mn(fa, fb)), -1.0);
}

static void powi(double a, double b, int k, double *lo, double *hi) {
    if (k % 2 == 0) {
        double ml = (a <= 0.0 && b >= 0.0) ? 0.0 : mn(fabs(a), fabs(b)), mh = mx(fabs(a), fabs(b));
        *lo = mx(dn1(dn1(dnk(pow(ml, k)))), 0.0); *hi = up1(up1(upk(pow(mh, k))));
    } else { *lo = dn1(dn1(dnk(pow(a, k)))); *hi = up1(up1(upk(pow(b, k)))); }
}

void certroa_round(long m, const double *x, double *up, double *dn) {
    for (long i = 0; i < m; ++i) { up[i] = up1(x[i]); dn[i] = dn1(x[i]); }
}

#define LANES for (int j = 0; j < BLOCK; ++j)
#define SET(l, h) do { double l_ = (l), h_ = (h); L[j] = l_; H[j] = h_; } while (0)

__attribute__((target_clones("avx2", "default")))
void certroa_tape_run(int ni, const int *op, const int *ia, const int *ib, const int *io, const double *kc,
                      int n, int nout, int nslot, long m, const double *lo, const double *hi,
                      double *olo, double *ohi, double *work) {
    double *WL = work, *WH = work + (long)nslot * BLOCK;
    for (long k0 = 0; k0 < m; k0 += BLOCK) {
        int nv = (m - k0) < BLOCK ? (int)(m - k0) : BLOCK;   /* valid lanes; the others repeat the last box */
        int bad[BLOCK];   /* a lane whose box left the domain of sqrt (lo < 0) or log (lo <= 0): every output of it
                             is [-inf, inf] (no bound), as Interval.sqrt / log give NaN; the values computed on the
                             domain part stay finite so that no NaN enters the min / max of later operations */
        for (int j = 0; j < BLOCK; ++j) bad[j] = 0;
        for (int j = 0; j < nv; ++j)
            for (int q = 0; q < nout; ++q) { olo[(k0 + j) * nout + q] = 0.0; ohi[(k0 + j) * nout + q] = 0.0; }
        for (int s = 0; s < ni; ++s) {
            double *L = WL + (long)io[s] * BLOCK, *H = WH + (long)io[s] * BLOCK;
            const double *aL = WL + (long)ia[s] * BLOCK, *aH = WH + (long)ia[s] * BLOCK;
            const double *bL = WL + (long)ib[s] * BLOCK, *bH = WH + (long)ib[s] * BLOCK;
            const double k = kc[s];
            switch (op[s]) {
            case I_IN:
                for (int j = 0; j < BLOCK; ++j) {
                    long r = k0 + (j < nv ? j : nv - 1);
                    double l = lo[r * n + ia[s]], h = hi[r * n + ia[s]];
                    L[j] = l != l ? -INFINITY : (l == INFINITY ? DBL_MAX : l);
                    H[j] = h != h ? INFINITY : (h == -INFINITY ? -DBL_MAX : h);
                }
                break;
            case I_OUT:
                for (int j = 0; j < nv; ++j) {
                    double l = aL[j], h = aH[j];
                    if (l != l || h != h || bad[j]) { l = -INFINITY; h = INFINITY; }
                    olo[(k0 + j) * nout + ib[s]] = l; ohi[(k0 + j) * nout + ib[s]] = h;
                }
                break;
            case I_CONST: _Pragma("GCC ivdep") LANES SET(k, k); break;
            case I_ASSIGN: _Pragma("GCC ivdep") LANES SET(aL[j], aH[j]); break;
            case I_ADD: _Pragma("GCC ivdep") LANES SET(dn1(aL[j] + bL[j]), up1(aH[j] + bH[j])); break;
            case I_SUB: _Pragma("GCC ivdep") LANES SET(dn1(aL[j] - bH[j]), up1(aH[j] - bL[j])); break;
            case I_MUL: _Pragma("GCC ivdep") LANES {
                double p1 = nz(aL[j] * bL[j]), p2 = nz(aL[j] * bH[j]), p3 = nz(aH[j] * bL[j]), p4 = nz(aH[j] * bH[j]);
                SET(dn1(mn(mn(p1, p2), mn(p3, p4))), up1(mx(mx(p1, p2), mx(p3, p4))));
            } break;
            case I_KMUL:
                if (k >= 0.0) { _Pragma("GCC ivdep") LANES SET(dn1(nz(k * aL[j])), up1(nz(k * aH[j]))); }
                else { _Pragma("GCC ivdep") LANES SET(dn1(nz(k * aH[j])), up1(nz(k * aL[j]))); }
                break;
            case I_KADD: _Pragma("GCC ivdep") LANES SET(dn1(aL[j] + k), up1(aH[j] + k)); break;
            case I_KSUBL: _Pragma("GCC ivdep") LANES SET(dn1(k - aH[j]), up1(k - aL[j])); break;
            case I_KSUBR: _Pragma("GCC ivdep") LANES SET(dn1(aL[j] - k), up1(aH[j] - k)); break;
            case I_KDIV:
                if (k > 0.0) { _Pragma("GCC ivdep") LANES SET(dn1(aL[j] / k), up1(aH[j] / k)); }
                else { _Pragma("GCC ivdep") LANES SET(dn1(aH[j] / k), up1(aL[j] / k)); }
                break;
            case I_RECIP: case I_DIV: _Pragma("GCC ivdep") LANES {
                double c = op[s] == I_DIV ? bL[j] : aL[j], d = op[s] == I_DIV ? bH[j] : aH[j];
                int zero = c <= 0.0 && d >= 0.0;
                double rl = zero ? -INFINITY : dn1(1.0 / d), rh = zero ? INFINITY : up1(1.0 / c);
                rl = rl == INFINITY ? DBL_MAX : rl;
                rh = rh == -INFINITY ? -DBL_MAX : rh;
                if (op[s] == I_RECIP) SET(rl, rh);
                else {
                    double p1 = nz(aL[j] * rl), p2 = nz(aL[j] * rh), p3 = nz(aH[j] * rl), p4 = nz(aH[j] * rh);
                    SET(dn1(mn(mn(p1, p2), mn(p3, p4))), up1(mx(mx(p1, p2), mx(p3, p4))));
                }
            } break;
            case I_NEG: _Pragma("GCC ivdep") LANES SET(-aH[j], -aL[j]); break;
            case I_TWICE: _Pragma("GCC ivdep") LANES SET(dn1(aL[j] + aL[j]), up1(aH[j] + aH[j])); break;
            case I_SQ: _Pragma("GCC ivdep") LANES {
                double a = aL[j], b = aH[j], l2 = a * a, h2 = b * b;
                SET(mx(dn1((a <= 0.0 && b >= 0.0) ? 0.0 : mn(l2, h2)), 0.0), up1(mx(l2, h2)));
            } break;
            case I_SQRT: LANES { bad[j] |= !(aL[j] >= 0.0);   /* outside the domain: no bound (I_OUT) */
                SET(mx(dn1(sqrt(mx(aL[j], 0.0))), 0.0), up1(sqrt(mx(aH[j], 0.0)))); } break;
            case I_EXP: LANES SET(mx(dnk(exp(aL[j])), 0.0), upk(exp(aH[j]))); break;
            case I_LOG: LANES { bad[j] |= !(aL[j] > 0.0);
                SET(aL[j] > 0.0 ? dnk(log(aL[j])) : -INFINITY, aH[j] > 0.0 ? upk(log(aH[j])) : -DBL_MAX); } break;
            case I_TANH: LANES SET(mx(dnk(tanh(aL[j])), -1.0), mn(upk(tanh(aH[j])), 1.0)); break;
            case I_ATAN: LANES SET(dnk(atan(aL[j])), upk(atan(aH[j]))); break;
            case I_FABS: _Pragma("GCC ivdep") LANES {
                double a = aL[j], b = aH[j];
                SET((a <= 0.0 && b >= 0.0) ? 0.0 : mn(fabs(a), fabs(b)), mx(fabs(a), fabs(b)));
            } break;
            case I_SIGN: _Pragma("GCC ivdep") LANES
                SET((double)((aL[j] > 0.0) - (aL[j] < 0.0)), (double)((aH[j] > 0.0) - (aH[j] < 0.0))); break;
            case I_POWI: LANES { double l, h; powi(aL[j], aH[j], (int)k, &l, &h); SET(l, h); } break;
            case I_SIN: LANES {
                double l, h; periodic(aL[j], aH[j], sin(aL[j]), sin(aH[j]), 0, &l, &h); SET(l, h); } break;
            case I_COS: LANES {
                double l, h; periodic(aL[j], aH[j], cos(aL[j]), cos(aH[j]), 1, &l, &h); SET(l, h); } break;
            case I_SINCOS: {  /* sin into slot o, cos into slot b */
                double *CL = WL + (long)ib[s] * BLOCK, *CH = WH + (long)ib[s] * BLOCK;
                LANES {
                    double a = aL[j], b = aH[j], sa, ca, sb, cb, l, h, cl, ch;
                    sincos(a, &sa, &ca); sincos(b, &sb, &cb);
                    periodic(a, b, sa, sb, 0, &l, &h);
                    periodic(a, b, ca, cb, 1, &cl, &ch);
                    L[j] = l; H[j] = h; CL[j] = cl; CH[j] = ch;
                }
            } break;
            }
        }
    }
}
""".replace("@BLOCK@", str(BLOCK)).replace("@LIBM_ULPS@", str(LIBM_ULPS)).replace("@ENUM@", _ENUM)
