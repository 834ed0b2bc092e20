/* piezoscan.control.pid in C: the PID (eq. 43's comparison law) on the reference model's
 * position, with output limits, back-calculation anti-windup and a filtered derivative.
 * p: PIDParams vector (PZ_PID_*), s: state (PZ_PIDS_*). */

/* pz-function: pz_pid_step (needs: pz_filtered_difference_step) */
static pz_real pz_pid_step(const pz_real *p, pz_real *s, pz_real r, pz_real xm, pz_real xm_dot,
                           pz_real y, pz_real dt)
{
    (void)r;
    (void)xm_dot;
    pz_real e = p[PZ_PID_SCALE] * (xm - y);
    pz_real d_input = p[PZ_PID_DMEAS] > PZ_R(0.0) ? -p[PZ_PID_SCALE] * y : e;
    pz_real d = pz_filtered_difference_step(p[PZ_PID_ALPHA], s + PZ_PIDS_DPREV, d_input, dt);
    pz_real v = p[PZ_PID_KP] * e + s[PZ_PIDS_INT] + p[PZ_PID_KD] * d;
    pz_real lo = p[PZ_PID_UMIN] > v ? p[PZ_PID_UMIN] : v; /* max(u_min, v) */
    pz_real u = p[PZ_PID_UMAX] < lo ? p[PZ_PID_UMAX] : lo; /* min(u_max, ...) */
    s[PZ_PIDS_INT] += dt * (p[PZ_PID_KI] * e + p[PZ_PID_KT] * (u - v));
    s[PZ_PIDS_OUT] = u;
    return u;
}

/* pz-function: pz_pid_report */
/* While the amplifier saturates, bleed the integral toward the applied output. */
static void pz_pid_report(const pz_real *p, pz_real *s, int saturated, pz_real u_applied,
                          pz_real dt)
{
    if (saturated) {
        s[PZ_PIDS_INT] += dt * p[PZ_PID_KT] * (u_applied - s[PZ_PIDS_OUT]);
        s[PZ_PIDS_OUT] = u_applied;
    }
}
