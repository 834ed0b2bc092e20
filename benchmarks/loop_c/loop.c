/*
 * The closed loop of one piezoscan axis in plain C, for the speed benchmark only.
 *
 * An independent re-implementation of piezoscan.loop.run_kernel (same algorithm, same order of
 * operations, double precision): sensor, shaper (FIR), reference model, controller (open /
 * PID / RMRAC), linearizer, amplifier, observer, actuator (asymmetric Bouc-Wen, midpoint sub-steps
 * along the voltage jump, then the hold), stage (exact ZOH). Every arithmetic expression keeps
 * the evaluation order of the Python kernels so that, compiled without -ffast-math, it gives
 * the same signals bit for bit on the same machine.
 *
 * Parameter and state layouts are those of the Python kernels (hysteresis.py, stage.py,
 * control/rmrac.py, control/pid.py, control/feedforward.py, loop.py). Matrices are 2x2,
 * row-major. ``out`` is n x 13, row-major, columns as loop._COL.
 *
 * Build: cc -O2 -shared -fPIC -o libloop.so loop.c -lm
 */
#include <math.h>

/* hysteresis.py */
enum { P_KV, P_X0, P_A, P_BETA, P_GAMMA, P_N, P_DELTA, P_FORM, P_SUBSTEPS, P_MAX_DU };
enum { S_H, S_U };
/* control/rmrac.py */
enum { R_P21, R_P22, R_L0, R_L1, R_L2, R_KS, R_EPS, R_ALPHA, R_FREEZE };
enum { R_PHI0, R_PHI1, R_PHI2, R_YPREV, R_VEL, R_SAT, R_EHAT };
/* control/pid.py */
enum { D_KP, D_KI, D_KD, D_SCALE, D_UMIN, D_UMAX, D_KT, D_ALPHA, D_DMEAS };
enum { D_INT, D_DPREV, D_DVAL, D_OUT };

#define N_OUT 13

static double sgn(double x)
{
    if (x > 0.0) return 1.0;
    if (x < 0.0) return -1.0;
    return 0.0;
}

/* numpy.round: round half to even (rint in the default rounding mode). */
static double np_round(double x) { return rint(x); }

/* hysteresis.dh_du */
static double dh_du(const double *p, double h, double direction)
{
    double ah = fabs(h);
    double n = p[P_N];
    double ahn1 = ah > 0.0 ? pow(ah, n - 1.0) : 0.0;
    double slope = p[P_A] - p[P_BETA] * direction * ahn1 * h - p[P_GAMMA] * ah * ahn1;
    if (p[P_FORM] == 1.0) slope += p[P_DELTA] * sgn(h);
    return slope;
}

/* hysteresis.bouc_wen_step */
static double bouc_wen_step(const double *p, double *s, double u, double dt)
{
    double h = s[S_H];
    double du = u - s[S_U];
    if (du != 0.0) {
        int m = (int)ceil(fabs(du) / p[P_MAX_DU]);
        if (m < 1) m = 1;
        if (m > (int)p[P_SUBSTEPS]) m = (int)p[P_SUBSTEPS];
        double step = du / m;
        double d = sgn(du);
        for (int i = 0; i < m; i++) {  /* explicit midpoint rule */
            double k1 = dh_du(p, h, d);
            h += step * dh_du(p, h + 0.5 * step * k1, d);
        }
    }
    double h_jump = h;
    if (p[P_FORM] == 0.0 && h != 0.0) {
        double h_hold = h + p[P_DELTA] * u * sgn(h) * dt;
        h = h_hold * h > 0.0 ? h_hold : 0.0;
    }
    s[S_H] = h;
    s[S_U] = u;
    return h_jump;
}

/* stage.second_order_step */
static double second_order_step(const double *Ad, const double *Bd, double *s, double v,
                                double f)
{
    double x = s[0];
    double xd = s[1];
    s[0] = Ad[0] * x + Ad[1] * xd + Bd[0] * v + Bd[1] * f;
    s[1] = Ad[2] * x + Ad[3] * xd + Bd[2] * v + Bd[3] * f;
    return x;
}

/* stage.amplifier_step */
static double amplifier_step(const double *p, double u, int *saturated)
{
    *saturated = 0;
    if (u > p[1]) {
        u = p[1];
        *saturated = 1;
    } else if (u < p[0]) {
        u = p[0];
        *saturated = 1;
    }
    if (p[2] > 0.0) u = p[0] + np_round((u - p[0]) / p[2]) * p[2];
    return u;
}

/* stage.sensor_step */
static double sensor_step(const double *p, double *s, double x, double noise)
{
    s[0] = p[0] * s[0] + (1.0 - p[0]) * x;
    double y = s[0] + noise;
    if (y > p[3]) y = p[3];
    else if (y < p[2]) y = p[2];
    if (p[1] > 0.0) y = p[2] + np_round((y - p[2]) / p[1]) * p[1];
    if (p[4] > 0.0) {
        double prev = s[1];
        s[1] = y;
        y = prev;
    }
    return y;
}

/* shaping.fir.fir_step */
static double fir_step(const double *taps, double *buf, long n, double x)
{
    for (long j = n - 1; j > 0; j--) buf[j] = buf[j - 1];
    buf[0] = x;
    double acc = 0.0;
    for (long j = 0; j < n; j++) acc += taps[j] * buf[j];
    return acc;
}

/* control/derivative.filtered_difference_step; s = [x_prev, derivative] */
static double filtered_difference_step(double alpha, double *s, double x, double dt)
{
    double raw = (x - s[0]) / dt;
    double d = alpha * s[1] + (1.0 - alpha) * raw;
    s[0] = x;
    s[1] = d;
    return d;
}

/* control/rmrac.rmrac_step */
static double rmrac_step(const double *p, double *s, double r, double xm, double xm_dot,
                         double y, double dt)
{
    double v = filtered_difference_step(p[R_ALPHA], s + R_YPREV, y, dt);
    double e = xm - y;
    double e_dot = xm_dot - v;
    double e_hat = p[R_P21] * e + p[R_P22] * e_dot;
    double robust;
    if (p[R_EPS] > 0.0) {
        robust = e_hat / p[R_EPS];
        robust = robust > -1.0 ? robust : -1.0; /* max(-1.0, robust) */
        robust = 1.0 < robust ? 1.0 : robust;   /* min(1.0, ...) */
    } else {
        robust = e_hat > 0.0 ? 1.0 : (e_hat < 0.0 ? -1.0 : 0.0);
    }
    double u = s[R_PHI0] * r + s[R_PHI1] * y + s[R_PHI2] * v + p[R_KS] * robust;
    if (!(p[R_FREEZE] > 0.0 && s[R_SAT] > 0.0)) {
        s[R_PHI0] += dt * p[R_L0] * e_hat * r;
        s[R_PHI1] += dt * p[R_L1] * e_hat * y;
        s[R_PHI2] += dt * p[R_L2] * e_hat * v;
    }
    s[R_EHAT] = e_hat;
    return u;
}

/* control/pid.pid_step */
static double pid_step(const double *p, double *s, double x_ref, double y, double dt)
{
    double e = p[D_SCALE] * (x_ref - y);
    double d_input = p[D_DMEAS] > 0.0 ? -p[D_SCALE] * y : e;
    double d = filtered_difference_step(p[D_ALPHA], s + D_DPREV, d_input, dt);
    double v = p[D_KP] * e + s[D_INT] + p[D_KD] * d;
    double lo = p[D_UMIN] > v ? p[D_UMIN] : v;     /* max(umin, v) */
    double u = p[D_UMAX] < lo ? p[D_UMAX] : lo;    /* min(umax, ...) */
    s[D_INT] += dt * (p[D_KI] * e + p[D_KT] * (u - v));
    s[D_OUT] = u;
    return u;
}

/* control.controller_step: 0 open, 1 PID, 2 RMRAC */
static double controller_step(int mode, const double *p, double *s, double r, double xm,
                              double xm_dot, double y, double dt)
{
    if (mode == 2) return rmrac_step(p, s, r, xm, xm_dot, y, dt);
    if (mode == 1) return pid_step(p, s, xm, y, dt);
    return p[0] * r;
}

/* loop.run_kernel. Returns 0. */
int run_loop(long n, const double *x_d, const double *f, const double *noise, double dt,
             const double *taps, long ntaps, double *shaper_buf, double r_scale,
             const double *Adm, const double *Bdm, double *s_ref, int mode, const double *cp,
             double *cs, int lin_on, const double *p_obs, double *s_obs, const double *amp_p,
             const double *p_act, double *s_act, const double *Ad, const double *Bd,
             double *s_stage, const double *sens_p, double *s_sens, double *out)
{
    for (long k = 0; k < n; k++) {
        double x = s_stage[0];
        double y = sensor_step(sens_p, s_sens, x, noise[k]);
        /* controller side: chain.chain_step */
        double r = fir_step(taps, shaper_buf, ntaps, x_d[k]) / r_scale;
        double xm = s_ref[0];
        double u = controller_step(mode, cp, cs, r, xm, s_ref[1], y, dt);
        second_order_step(Adm, Bdm, s_ref, r, 0.0);
        double u_ff = lin_on ? u - s_obs[S_H] / p_obs[P_KV] : u;
        int sat;
        double u_a = amplifier_step(amp_p, u_ff, &sat);
        if (lin_on) bouc_wen_step(p_obs, s_obs, u_a, dt);
        /* control.report_saturation */
        if (mode == 2) {
            cs[R_SAT] = sat ? 1.0 : 0.0;
        } else if (mode == 1 && sat) {
            double u_app = u_a + (u - u_ff);
            cs[D_INT] += dt * cp[D_KT] * (u_app - cs[D_OUT]);
            cs[D_OUT] = u_app;
        }
        /* plant side: loop.plant_step */
        double h = bouc_wen_step(p_act, s_act, u_a, dt);
        double v = (p_act[P_KV] * u_a + p_act[P_X0] + h) / p_act[P_KV];
        second_order_step(Ad, Bd, s_stage, v, f[k]);
        double *o = out + k * N_OUT;
        o[0] = r;
        o[1] = xm;
        o[2] = x;
        o[3] = y;
        o[4] = u;
        o[5] = u_a;
        o[6] = h;
        o[7] = s_obs[S_H];
        if (mode == 2) {
            o[8] = cs[R_PHI0];
            o[9] = cs[R_PHI1];
            o[10] = cs[R_PHI2];
            o[11] = cs[R_EHAT];
        }
        o[12] = sat ? 1.0 : 0.0;
    }
    return 0;
}
