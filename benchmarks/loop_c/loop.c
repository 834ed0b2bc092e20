/*
 * The closed loop of one piezoscan axis in plain C, for the speed benchmark.
 *
 * This file holds only the loop (piezoscan.loop.run_kernel). The blocks' C is the package's
 * own (the .c files beside the package modules, the code `piezoscan export-c` ships, the
 * controller side its pz_chain_step), put in front of this file by loop_c/__init__.py with the
 * layout enums generated from the Python constants and the controller chosen at run time.
 * Compiled without -ffast-math it gives the signals of the numba loop bit for bit.
 *
 * ``out`` is n x 13, row-major, columns as piezoscan.loop.SIGNALS[2:].
 */
#define N_OUT 13

int run_loop(long n, const double *x_d, const double *f, const double *noise, double dt,
             const double *taps, long ntaps, double *shaper_buf, double r_scale,
             const double *Adm, const double *Bdm, double *s_ref, int mode, const double *cp,
             double *cs, int lin_on, const double *p_obs, double *s_obs, const double *amp_p,
             const double *p_act, double *s_act, const double *p_creep, double *s_creep,
             int n_creep, const double *Ad, const double *Bd,
             double *s_stage, int n_modes, const double *sens_p, double *s_sens, double *out)
{
    pz_loop_mode = mode;
    for (long k = 0; k < n; k++) {
        double x = pz_stage_position(s_stage, n_modes);
        double y = pz_sensor_step(sens_p, s_sens, x, noise[k]);
        /* controller side: chain.chain_step */
        double rxu[3];
        int sat;
        double u_a = pz_chain_step(taps, shaper_buf, ntaps, r_scale, Adm, Bdm, s_ref, cp, cs,
                                   lin_on, p_obs, s_obs, amp_p, x_d[k], y, dt, rxu, &sat);
        double r = rxu[0], xm = rxu[1], u = rxu[2];
        /* plant side: plant.plant_step */
        double h = pz_plant_step(p_act, s_act, p_creep, s_creep, n_creep, Ad, Bd, s_stage,
                                 n_modes, u_a, f[k], dt);
        double *o = out + k * N_OUT;
        o[0] = r;
        o[1] = xm;
        o[2] = x;
        o[3] = y;
        o[4] = u;
        o[5] = u_a;
        o[6] = h;
        o[7] = s_obs[PZ_BWS_H];
        if (mode == 2) {
            o[8] = cs[PZ_RMS_PHI0];
            o[9] = cs[PZ_RMS_PHI1];
            o[10] = cs[PZ_RMS_PHI2];
            o[11] = cs[PZ_RMS_EHAT];
        }
        o[12] = sat ? 1.0 : 0.0;
    }
    return 0;
}
