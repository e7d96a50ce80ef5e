/* maggi_batch.c: the compiled batched sweep core -- N closed-loop tracking runs at once.
 *
 * The glue only: the robot's equations are the generated maggi_model.c (maggi_setup, maggi_rhs_cs,
 * from the sympy derivation), the tracking law the generated maggi_control.h (traced from
 * maggibot.core.control_law).  Per communication step of every robot: the law on the measured
 * samples, then the classical RK4 in n equal sub-steps with the torques held (the FMU's scheme,
 * maggibot.core.integrator.rk4), and the per-run figures of maggibot.numerics.batched.track.
 * State is structure-of-arrays x[state][robot].  Called through ctypes by maggibot.numerics.compiled.
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "maggi_control.h"
#include "maggi_model.h"

#define NREF 8 /* per-sample reference row: xr, yr, cr, sr, vr, wr, ff1, ff2 */

/* Figures, in the order of maggibot.numerics.batched.FIGURES. */
enum { F_E_MAX, F_E_RMS, F_E_FINAL, F_M1_PEAK, F_M2_PEAK, F_M1_RMS, F_M2_RMS, F_ENERGY, NFIG };

int maggi_batch_abi(void) { return 1; }
int maggi_batch_nfig(void) { return NFIG; }
int maggi_batch_nk(void) { return MAGGI_CONTROL_NK; }

/* cos and sin of beta0 + d from cb0 = cos(beta0), sb0 = sin(beta0) by angle addition, with
 * sin d and 1 - cos d from their Taylor series for |d| <= 1/32 (truncation below 1e-18 relative,
 * so within an ulp or two of libm on the rounded sum); libm on beta otherwise (and for NaN). */
static inline void turned(double cb0, double sb0, double beta, double d, double *cb, double *sb)
{
    if (fabs(d) <= 0.03125) {
        const double q = d * d;
        const double sd = d + d * q * (-1.0 / 6.0 + q * (1.0 / 120.0 + q * (-1.0 / 5040.0 + q / 362880.0)));
        const double vd = q * (0.5 - q * (1.0 / 24.0 - q * (1.0 / 720.0 - q * (1.0 / 40320.0 - q / 3628800.0))));
        *cb = cb0 - (sb0 * sd + cb0 * vd);
        *sb = sb0 + (cb0 * sd - sb0 * vd);
    } else {
        *cb = cos(beta);
        *sb = sin(beta);
    }
}

/* One classical RK4 sub-step of h [s], torques held; cb0, sb0: cos, sin of x[2]. */
static inline void rk4_substep(const maggi_consts *c, double x[MAGGI_NX], double cb0, double sb0, double M1,
                        double M2, double h)
{
    double k1[MAGGI_NX], k2[MAGGI_NX], k3[MAGGI_NX], k4[MAGGI_NX], xt[MAGGI_NX], cb, sb;
    const double h2 = 0.5 * h, h6 = h / 6.0;
    int i;
    maggi_rhs_cs(c, x, cb0, sb0, M1, M2, k1);
    for (i = 0; i < MAGGI_NX; i++) xt[i] = x[i] + h2 * k1[i];
    turned(cb0, sb0, xt[2], h2 * k1[2], &cb, &sb);
    maggi_rhs_cs(c, xt, cb, sb, M1, M2, k2);
    for (i = 0; i < MAGGI_NX; i++) xt[i] = x[i] + h2 * k2[i];
    turned(cb0, sb0, xt[2], h2 * k2[2], &cb, &sb);
    maggi_rhs_cs(c, xt, cb, sb, M1, M2, k3);
    for (i = 0; i < MAGGI_NX; i++) xt[i] = x[i] + h * k3[i];
    turned(cb0, sb0, xt[2], h * k3[2], &cb, &sb);
    maggi_rhs_cs(c, xt, cb, sb, M1, M2, k4);
    for (i = 0; i < MAGGI_NX; i++) x[i] = x[i] + h6 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]);
}

/* Robots advanced together, lane by lane within each phase of a step: their dependency chains are
 * independent, so the CPU overlaps them (one robot alone is latency-bound). */
#define LANES 4

static void unpack_params(const double *pp, maggi_params *p)
{
    p->m1 = pp[0]; p->m2 = pp[1]; p->m4 = pp[2]; p->r = pp[3]; p->l1 = pp[4]; p->l2 = pp[5];
    p->Iz1 = pp[6]; p->Iz2 = pp[7]; p->Ix1 = pp[8]; p->Ix2 = pp[9]; p->Iz4 = pp[10];
    p->N1 = pp[11]; p->N2 = pp[12]; p->f1 = pp[13]; p->f2 = pp[14]; p->rolling_eps = pp[15];
    p->rolling_model = (int)pp[16];
}

/* Run N robots through n_steps communication steps of H [s] (n_sub RK4 sub-steps each).
 *   params  [N][17]: per robot the 16 reals of maggi_params in struct order, then
 *           rolling_model as a double (0 paper, 1 smooth);
 *   x       [MAGGI_NX][N]: initial states in, final states out;
 *   mp, g   the controller's model parameters and gains (maggi_control_setup);
 *   ref     [n_steps + 1][NREF]: the commanded samples (row n_steps: only xr, yr are read);
 *   fig     [NFIG][N] out: figures; status [N] out: 0 ok, k + 1 = state not finite after step k.
 * Returns 0. */
int maggi_batch_track(long N, const double *params, double *x, const double *mp, const double *g,
                      double Ts, const double *ref, long n_steps, long n_sub, double *fig, long *status)
{
    double kc[MAGGI_CONTROL_NK];
    const double h = Ts / (double)n_sub;
    long i0;
    maggi_control_setup(mp, g, Ts, kc);
    for (i0 = 0; i0 < N; i0 += LANES) {
        const int nl = N - i0 < LANES ? (int)(N - i0) : LANES;
        maggi_consts c[LANES];
        double s[LANES][MAGGI_NX], i1[LANES], i2[LANES], M1[LANES], M2[LANES], cb[LANES], sb[LANES];
        double e_max[LANES], e_sq[LANES], e[LANES], p1[LANES], p2[LANES], q1[LANES], q2[LANES];
        double energy[LANES], a1[LANES], a2[LANES], ctl[4];
        long st[LANES], k, j;
        int l;
        for (l = 0; l < LANES; l++) { /* spare lanes repeat the last robot; their results are dropped */
            const long i = i0 + (l < nl ? l : nl - 1);
            maggi_params p;
            unpack_params(params + i * 17, &p);
            maggi_setup(&p, &c[l]);
            for (j = 0; j < MAGGI_NX; j++) s[l][j] = x[j * N + i];
            i1[l] = i2[l] = 0.0;
            e_max[l] = e_sq[l] = e[l] = p1[l] = p2[l] = q1[l] = q2[l] = energy[l] = 0.0;
            st[l] = 0;
        }
        for (k = 0;; k++) {
            const double *rk = ref + k * NREF;
            for (l = 0; l < LANES; l++) {
                const double dx = s[l][0] - rk[0], dy = s[l][1] - rk[1];
                e[l] = dx * dx + dy * dy; /* squared until the end: sqrt is monotonic */
                if (e[l] > e_max[l]) e_max[l] = e[l];
                e_sq[l] += e[l];
            }
            if (k == n_steps) break;
            for (l = 0; l < LANES; l++) {
                cb[l] = cos(s[l][2]);
                sb[l] = sin(s[l][2]);
            }
            for (l = 0; l < LANES; l++) {
                maggi_control_law(kc, rk[0], rk[1], rk[2], rk[3], rk[4], rk[5], rk[6], rk[7], s[l][0], s[l][1],
                                  cb[l], sb[l], s[l][5], s[l][6], i1[l], i2[l], ctl);
                M1[l] = ctl[0];
                M2[l] = ctl[1];
                i1[l] = ctl[2];
                i2[l] = ctl[3];
                a1[l] = s[l][3];
                a2[l] = s[l][4];
            }
            for (l = 0; l < LANES; l++) rk4_substep(&c[l], s[l], cb[l], sb[l], M1[l], M2[l], h);
            for (j = 1; j < n_sub; j++)
                for (l = 0; l < LANES; l++) rk4_substep(&c[l], s[l], cos(s[l][2]), sin(s[l][2]), M1[l], M2[l], h);
            for (l = 0; l < LANES; l++) {
                if (fabs(M1[l]) > p1[l]) p1[l] = fabs(M1[l]);
                if (fabs(M2[l]) > p2[l]) p2[l] = fabs(M2[l]);
                q1[l] += M1[l] * M1[l];
                q2[l] += M2[l] * M2[l];
                energy[l] += M1[l] * (s[l][3] - a1[l]) + M2[l] * (s[l][4] - a2[l]);
                if (!st[l] && !(isfinite(s[l][0] + s[l][1] + s[l][2] + s[l][3] + s[l][4] + s[l][5] + s[l][6]) &&
                                isfinite(M1[l] + M2[l]))) {
                    st[l] = k + 1;
                    for (j = 0; j < MAGGI_NX; j++) s[l][j] = 0.0; /* park it: no NaN arithmetic */
                }
            }
        }
        for (l = 0; l < nl; l++) {
            const long i = i0 + l;
            for (j = 0; j < MAGGI_NX; j++) x[j * N + i] = st[l] ? NAN : s[l][j];
            status[i] = st[l];
            if (st[l]) {
                for (j = 0; j < NFIG; j++) fig[j * N + i] = NAN;
                continue;
            }
            fig[F_E_MAX * N + i] = sqrt(e_max[l]);
            fig[F_E_RMS * N + i] = sqrt(e_sq[l] / (double)(n_steps + 1));
            fig[F_E_FINAL * N + i] = sqrt(e[l]);
            fig[F_M1_PEAK * N + i] = p1[l];
            fig[F_M2_PEAK * N + i] = p2[l];
            fig[F_M1_RMS * N + i] = sqrt(q1[l] / (double)n_steps);
            fig[F_M2_RMS * N + i] = sqrt(q2[l] / (double)n_steps);
            fig[F_ENERGY * N + i] = energy[l];
        }
    }
    return 0;
}
