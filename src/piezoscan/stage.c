/* piezoscan.stage in C: a second-order axis stepped by its exact ZOH matrices (eq. 41, and the
 * reference model eq. 42). Matrices are 2 x 2, row-major. */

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
