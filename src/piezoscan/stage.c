/* piezoscan.stage in C: a second-order axis stepped by its exact ZOH matrices (eq. 41, and the
 * reference model eq. 42), the amplifier (limits, DAC) and the sensor (bandwidth, range, ADC,
 * one-sample delay). Matrices are 2 x 2, row-major. */

/* pz-function: pz_second_order_step */
/* Advance s = [x, x'] by one sample with input v and disturbance f; returns x before. */
static pz_real pz_second_order_step(const pz_real *Ad, const pz_real *Bd, pz_real *s, pz_real v,
                                    pz_real f)
{
    pz_real x = s[0];
    pz_real xd = s[1];
    s[0] = Ad[0] * x + Ad[1] * xd + Bd[0] * v + Bd[1] * f;
    s[1] = Ad[2] * x + Ad[3] * xd + Bd[2] * v + Bd[3] * f;
    return x;
}

/* pz-function: pz_amplifier_step */
/* p = [u_min, u_max, lsb]: the applied voltage; *saturated = 1 at a limit. */
static pz_real pz_amplifier_step(const pz_real *p, pz_real u, int *saturated)
{
    *saturated = 0;
    if (u > p[1]) {
        u = p[1];
        *saturated = 1;
    } else if (u < p[0]) {
        u = p[0];
        *saturated = 1;
    }
    if (p[2] > PZ_R(0.0)) u = p[0] + PZ_RINT((u - p[0]) / p[2]) * p[2];
    return u;
}

/* pz-function: pz_sensor_step */
/* p = [alpha, lsb, y_min, y_max, delay], s = [filter, delayed reading]: the reading y (m). */
static pz_real pz_sensor_step(const pz_real *p, pz_real *s, pz_real x, pz_real noise)
{
    s[0] = p[0] * s[0] + (PZ_R(1.0) - p[0]) * x;
    pz_real y = s[0] + noise;
    if (y > p[3]) y = p[3];
    else if (y < p[2]) y = p[2];
    if (p[1] > PZ_R(0.0)) y = p[2] + PZ_RINT((y - p[2]) / p[1]) * p[1];
    if (p[4] > PZ_R(0.0)) {
        pz_real prev = s[1];
        s[1] = y;
        y = prev;
    }
    return y;
}
