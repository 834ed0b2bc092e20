/* piezoscan.shaping.fir in C: the input shaper as an FIR filter on the desired displacement. */

/* pz-function: pz_fir_step */
/* Shift x into the delay line buf (n taps) and return sum(taps * buf). */
static pz_real pz_fir_step(const pz_real *taps, pz_real *buf, long n, pz_real x)
{
    for (long j = n - 1; j > 0; j--) buf[j] = buf[j - 1];
    buf[0] = x;
    pz_real acc = PZ_R(0.0);
    for (long j = 0; j < n; j++) acc += taps[j] * buf[j];
    return acc;
}
