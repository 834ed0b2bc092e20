/* piezoscan.control.derivative in C: a backward difference through a first-order low-pass. */

/* pz-function: pz_filtered_difference_step */
/* s = [x_prev, derivative] (inside a controller's state), updated; returns the derivative. */
static pz_real pz_filtered_difference_step(pz_real alpha, pz_real *s, pz_real x, pz_real dt)
{
    pz_real raw = (x - s[PZ_DIFF_PREV]) / dt;
    pz_real d = alpha * s[PZ_DIFF_DERIV] + (PZ_R(1.0) - alpha) * raw;
    s[PZ_DIFF_PREV] = x;
    s[PZ_DIFF_DERIV] = d;
    return d;
}
