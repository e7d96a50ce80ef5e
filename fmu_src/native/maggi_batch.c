/* maggi_batch.c: the compiled batched sweep core -- N closed-loop tracking runs at once.
 *
 * The glue only: the robot's equations are the generated maggi_model.c (maggi_setup, maggi_rhs_cs,
 * from the sympy derivation), the tracking law the generated maggi_control.h (traced from
 * maggibot.core.control_law).  Per communication step of every robot: the law on the measured
 * samples (torques limited as TrackingController.step), the friction each wheel needs at the
 * sample with the new torques (the generated maggi_mu_req_sq_lanes, as the sweep's FMU loop reads
 * mu_req1, mu_req2), then the classical RK4 in n equal sub-steps with the torques held (the FMU's
 * scheme, maggibot.core.integrator.rk4), and the per-run figures of maggibot.numerics.batched.track.
 * State is structure-of-arrays x[state][robot].  Called through ctypes by maggibot.numerics.compiled.
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "maggi_control.h"
#include "maggi_lanes.h"
#include "maggi_model.h"

#define NREF 8 /* per-sample reference row: xr, yr, cr, sr, vr, wr, ff1, ff2 */

/* Figures, in the order of maggibot.numerics.batched.FIGURES. */
enum { F_E_MAX, F_E_RMS, F_E_FINAL, F_M1_PEAK, F_M2_PEAK, F_M1_RMS, F_M2_RMS, F_ENERGY, F_MU_REQ_PEAK, NFIG };

/* Per-robot parameter row: the 17 reals of maggi_params in struct order, then rolling_model. */
#define NPAR 18

int maggi_batch_abi(void) { return 2; }
int maggi_batch_npar(void) { return NPAR; }
int maggi_batch_nfig(void) { return NFIG; }
int maggi_batch_nk(void) { return MAGGI_CONTROL_NK; }

#define L MAGGI_LANES
#define TRIG_DMAX 0.03125

/* cos and sin of beta0 + d from cb0 = cos(beta0), sb0 = sin(beta0) by angle addition, with
 * sin d and 1 - cos d from their Taylor series for |d| <= TRIG_DMAX (truncation below 1e-18
 * relative, so within an ulp or two of libm on the rounded sum); the lanes with a larger |d|
 * (or NaN) take libm on beta. */
static inline void turned_lanes(const double *restrict cb0, const double *restrict sb0,
                                const double *restrict beta, const double *restrict d,
                                double *restrict cb, double *restrict sb)
{
    int l, far = 0;
    for (l = 0; l < L; l++) {
        const double q = d[l] * d[l];
        const double sd = d[l] + d[l] * q * (-1.0 / 6.0 + q * (1.0 / 120.0 + q * (-1.0 / 5040.0 + q / 362880.0)));
        const double vd = q * (0.5 - q * (1.0 / 24.0 - q * (1.0 / 720.0 - q * (1.0 / 40320.0 - q / 3628800.0))));
        cb[l] = cb0[l] - (sb0[l] * sd + cb0[l] * vd);
        sb[l] = sb0[l] + (cb0[l] * sd - sb0[l] * vd);
        far |= !(fabs(d[l]) <= TRIG_DMAX);
    }
    if (far)
        for (l = 0; l < L; l++)
            if (!(fabs(d[l]) <= TRIG_DMAX)) {
                cb[l] = cos(beta[l]);
                sb[l] = sin(beta[l]);
            }
}

/* One classical RK4 sub-step of h [s] for the lanes, torques held (the FMU's scheme,
 * maggibot.core.integrator.rk4); s[j][l] state j of lane l; cb0, sb0: cos, sin of s[2].
 * The stage values of xA, yA, alpha1, alpha2 are not formed: the derivatives do not use them.
 * q1, q2 (not NULL): mu_req1^2, mu_req2^2 at the start of the sub-step (from the first stage). */
static inline void rk4_lanes(int model, const double K[][L], double s[MAGGI_NX][L], const double *cb0,
                             const double *sb0, const double *M1, const double *M2, double h,
                             double *restrict q1, double *restrict q2)
{
    double dx[4][5][L], b[L], w1[L], w2[L], d[L], cb[L], sb[L], R1[L], R2[L];
    const double h2 = 0.5 * h, h6 = h / 6.0;
    int st, l;
    maggi_rolling_lanes(model, K, s[5], s[6], R1, R2);
    maggi_rhs_lanes(K, cb0, sb0, s[5], s[6], M1, M2, R1, R2, dx[0][0], dx[0][1], dx[0][2], dx[0][3], dx[0][4]);
    if (q1) maggi_mu_req_sq_lanes(K, s[5], s[6], dx[0][3], dx[0][4], M1, M2, R1, R2, q1, q2);
    for (st = 1; st < 4; st++) {
        const double c = st < 3 ? h2 : h;
        for (l = 0; l < L; l++) {
            d[l] = c * dx[st - 1][2][l];
            b[l] = s[2][l] + d[l];
            w1[l] = s[5][l] + c * dx[st - 1][3][l];
            w2[l] = s[6][l] + c * dx[st - 1][4][l];
        }
        turned_lanes(cb0, sb0, b, d, cb, sb);
        maggi_rolling_lanes(model, K, w1, w2, R1, R2);
        maggi_rhs_lanes(K, cb, sb, w1, w2, M1, M2, R1, R2, dx[st][0], dx[st][1], dx[st][2], dx[st][3], dx[st][4]);
    }
    for (l = 0; l < L; l++) {
        /* the stage rates are the derivatives of alpha1, alpha2 */
        const double r1a = s[5][l], r2a = s[6][l];
        const double r1b = s[5][l] + h2 * dx[0][3][l], r2b = s[6][l] + h2 * dx[0][4][l];
        const double r1c = s[5][l] + h2 * dx[1][3][l], r2c = s[6][l] + h2 * dx[1][4][l];
        const double r1d = s[5][l] + h * dx[2][3][l], r2d = s[6][l] + h * dx[2][4][l];
        s[0][l] = s[0][l] + h6 * (dx[0][0][l] + 2.0 * (dx[1][0][l] + dx[2][0][l]) + dx[3][0][l]);
        s[1][l] = s[1][l] + h6 * (dx[0][1][l] + 2.0 * (dx[1][1][l] + dx[2][1][l]) + dx[3][1][l]);
        s[2][l] = s[2][l] + h6 * (dx[0][2][l] + 2.0 * (dx[1][2][l] + dx[2][2][l]) + dx[3][2][l]);
        s[3][l] = s[3][l] + h6 * (r1a + 2.0 * (r1b + r1c) + r1d);
        s[4][l] = s[4][l] + h6 * (r2a + 2.0 * (r2b + r2c) + r2d);
        s[5][l] = s[5][l] + h6 * (dx[0][3][l] + 2.0 * (dx[1][3][l] + dx[2][3][l]) + dx[3][3][l]);
        s[6][l] = s[6][l] + h6 * (dx[0][4][l] + 2.0 * (dx[1][4][l] + dx[2][4][l]) + dx[3][4][l]);
    }
}

static void unpack_params(const double *pp, maggi_params *p)
{
    p->m1 = pp[0]; p->m2 = pp[1]; p->m4 = pp[2]; p->r = pp[3]; p->l1 = pp[4]; p->l2 = pp[5];
    p->Iz1 = pp[6]; p->Iz2 = pp[7]; p->Ix1 = pp[8]; p->Ix2 = pp[9]; p->Iz4 = pp[10];
    p->N1 = pp[11]; p->N2 = pp[12]; p->f1 = pp[13]; p->f2 = pp[14]; p->rolling_eps = pp[15];
    p->mu = pp[16]; p->rolling_model = (int)pp[17];
}

/* Run N robots through n_steps communication steps of H [s] (n_sub RK4 sub-steps each), in
 * groups of MAGGI_LANES robots advanced together (structure of arrays: the compiler vectorises
 * across them).
 *   params  [N][NPAR]: per robot the 17 reals of maggi_params in struct order, then
 *           rolling_model as a double (0 paper, 1 smooth; the same for all N);
 *   x       [MAGGI_NX][N]: initial states in, final states out;
 *   mp, g   the controller's model parameters and gains (maggi_control_setup);
 *   M_max   the controller's torque limit [N.m] (TrackingController.torque_limit);
 *   ref     [n_steps + 1][NREF]: the commanded samples (row n_steps: only xr, yr are read);
 *   fig     [NFIG][N] out: figures; status [N] out: 0 ok, k + 1 = state not finite after step k.
 * Returns 0, or -1 if the robots do not share one rolling model. */
int maggi_batch_track(long N, const double *params, double *x, const double *mp, const double *g,
                      double M_max, double Ts, const double *ref, long n_steps, long n_sub, double *fig,
                      long *status)
{
    double kc[MAGGI_CONTROL_NK];
    const double h = Ts / (double)n_sub;
    const int model = N > 0 ? (int)params[NPAR - 1] : 0;
    long i0;
    for (i0 = 0; i0 < N; i0++)
        if ((int)params[i0 * NPAR + NPAR - 1] != model) return -1;
    maggi_control_setup(mp, g, Ts, kc);
    for (i0 = 0; i0 < N; i0 += L) {
        const int nl = N - i0 < L ? (int)(N - i0) : L;
        double K[MAGGI_NK][L];
        double s[MAGGI_NX][L], i1[L], i2[L], M1[L], M2[L], cb[L], sb[L], a1[L], a2[L];
        double e_max[L], e_sq[L], e[L], p1[L], p2[L], q1[L], q2[L], energy[L], ctl[4];
        double mu1[L], mu2[L], mu_sq[L]; /* mu_req_i^2 at the sample, the peak of both */
        long st[L], k, j;
        int l;
        for (l = 0; l < L; l++) { /* spare lanes repeat the last robot; their results are dropped */
            const long i = i0 + (l < nl ? l : nl - 1);
            maggi_params p;
            maggi_consts c;
            unpack_params(params + i * NPAR, &p);
            maggi_setup(&p, &c);
            for (j = 0; j < MAGGI_NK; j++) K[j][l] = c.k[j];
            for (j = 0; j < MAGGI_NX; j++) s[j][l] = x[j * N + i];
            i1[l] = i2[l] = 0.0;
            e_max[l] = e_sq[l] = e[l] = p1[l] = p2[l] = q1[l] = q2[l] = energy[l] = mu_sq[l] = 0.0;
            st[l] = 0;
        }
        for (k = 0;; k++) {
            const double *rk = ref + k * NREF;
            for (l = 0; l < L; l++) {
                const double dx = s[0][l] - rk[0], dy = s[1][l] - rk[1];
                e[l] = dx * dx + dy * dy; /* squared until the end: sqrt is monotonic */
                e_max[l] = e[l] > e_max[l] ? e[l] : e_max[l];
                e_sq[l] += e[l];
            }
            if (k == n_steps) break;
            for (l = 0; l < L; l++) {
                cb[l] = cos(s[2][l]);
                sb[l] = sin(s[2][l]);
            }
            for (l = 0; l < L; l++) {
                maggi_control_law(kc, rk[0], rk[1], rk[2], rk[3], rk[4], rk[5], rk[6], rk[7], s[0][l], s[1][l],
                                  cb[l], sb[l], s[5][l], s[6][l], i1[l], i2[l], M_max, ctl);
                M1[l] = ctl[0];
                M2[l] = ctl[1];
                i1[l] = ctl[2];
                i2[l] = ctl[3];
                a1[l] = s[3][l];
                a2[l] = s[4][l];
            }
            rk4_lanes(model, (const double(*)[L])K, s, cb, sb, M1, M2, h, mu1, mu2);
            for (j = 1; j < n_sub; j++) {
                for (l = 0; l < L; l++) {
                    cb[l] = cos(s[2][l]);
                    sb[l] = sin(s[2][l]);
                }
                rk4_lanes(model, (const double(*)[L])K, s, cb, sb, M1, M2, h, NULL, NULL);
            }
            for (l = 0; l < L; l++) {
                const double m1 = fabs(M1[l]), m2 = fabs(M2[l]);
                p1[l] = m1 > p1[l] ? m1 : p1[l];
                p2[l] = m2 > p2[l] ? m2 : p2[l];
                q1[l] += M1[l] * M1[l];
                q2[l] += M2[l] * M2[l];
                energy[l] += M1[l] * (s[3][l] - a1[l]) + M2[l] * (s[4][l] - a2[l]);
                const double qm = mu1[l] > mu2[l] ? mu1[l] : mu2[l]; /* sqrt is monotonic: the root at the end */
                mu_sq[l] = qm > mu_sq[l] ? qm : mu_sq[l];
            }
            for (l = 0; l < L; l++)
                if (!st[l] && !(isfinite(s[0][l] + s[1][l] + s[2][l] + s[3][l] + s[4][l] + s[5][l] + s[6][l]) &&
                                isfinite(M1[l] + M2[l] + mu1[l] + mu2[l]))) {
                    st[l] = k + 1;
                    for (j = 0; j < MAGGI_NX; j++) s[j][l] = 0.0; /* park it: no NaN arithmetic */
                }
        }
        for (l = 0; l < nl; l++) {
            const long i = i0 + l;
            for (j = 0; j < MAGGI_NX; j++) x[j * N + i] = st[l] ? NAN : s[j][l];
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
            fig[F_MU_REQ_PEAK * N + i] = sqrt(mu_sq[l]);
        }
    }
    return 0;
}
