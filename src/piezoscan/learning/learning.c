/* piezoscan.learning in C: the plug-in repetitive controller (repetitive.rc_step) and the
 * iterative learning controller (ilc.ilc_step and ilc.ilc_update), each in the arithmetic
 * order of its Python kernel. The sample counters are C longs in the caller's struct (the
 * Python kernels keep them as floats in their state vectors), so a float build counts
 * exactly past 2^24 samples. */

/* pz-function: pz_rc_step */
/* Repetitive control: u_rc[k] = sum_j q_j (u_rc[k - N + j] + kr e[k - N + m + j]).
 * q: the 2 half + 1 taps of the zero-phase Q (q[half] the centre); w: the delay line of
 * size = N + half + 1 holding u_rc[i] + kr e[i + lead]; *pos: its slot of this sample;
 * *wait: samples left before the first period. Returns u_rc (V) for the error e (m). */
static pz_real pz_rc_step(const pz_real *q, long half, long n, long lead, long size,
                          pz_real kr, pz_real *w, long *pos, long *wait, pz_real e)
{
    long k = *pos, c, j, lo, hi;
    pz_real u;
    if (*wait > 0) {
        (*wait)--;
        return PZ_R(0.0);
    }
    c = k - n; /* slot of w[k - N], the centre of Q */
    if (c < 0) c += size;
    u = q[half] * w[c];
    if (c >= half && c + half < size) { /* the window does not wrap */
        for (j = 1; j <= half; j++) u += q[half + j] * (w[c - j] + w[c + j]);
    } else {
        for (j = 1; j <= half; j++) { /* symmetric taps: q_j (w[c - j] + w[c + j]) */
            lo = c - j;
            if (lo < 0) lo += size;
            hi = c + j;
            if (hi >= size) hi -= size;
            u += q[half + j] * (w[lo] + w[hi]);
        }
    }
    w[k] = u;
    j = k - lead;
    if (j < 0) j += size;
    w[j] += kr * e;
    k++;
    *pos = (k == size) ? 0 : k;
    return u;
}

/* pz-function: pz_ilc_play */
/* ILC, each sample: store the error e (m) of sample *pos of the period and return the stored
 * correction u_ff (V) of that sample. After the period's last sample *due is set: the
 * update (pz_ilc_update) is to run before the next sample. *wait: samples left before the
 * first period. */
static pz_real pz_ilc_play(const pz_real *u_ff, pz_real *e_buf, long n, long *pos, long *wait,
                           pz_real e, int *due)
{
    long j;
    if (*wait > 0) {
        (*wait)--;
        return PZ_R(0.0);
    }
    j = *pos;
    e_buf[j] = e;
    *pos = (j + 1 == n) ? 0 : j + 1;
    if (j == n - 1) *due = 1;
    return u_ff[j];
}

/* pz-function: pz_ilc_fir */
/* out[j] += sum_i taps[i] x[(j - before + i) mod n] for every j: the loop over the taps
 * outside, the samples inside, each out[j] adding its terms in the order of the taps (ilc's
 * _periodic_fir, whose periodic extension of x is read here in its three pieces). */
static void pz_ilc_fir(const pz_real *taps, long m, long before, const pz_real *x,
                       pz_real *out, long n)
{
    long i, j, o, lo, hi, t;
    for (i = 0; i < m; i++) {
        pz_real c = taps[i];
        o = i - before;
        if (o > -n && o < n) {
            lo = o < 0 ? -o : 0;    /* below lo, j + o wraps from below */
            hi = o > 0 ? n - o : n; /* from hi, j + o wraps from above */
            for (j = 0; j < lo; j++) out[j] += c * x[j + o + n];
            for (j = lo; j < hi; j++) out[j] += c * x[j + o];
            for (j = hi; j < n; j++) out[j] += c * x[j + o - n];
        } else { /* a filter longer than the period wraps more than once */
            for (j = 0; j < n; j++) {
                t = (j + o) % n;
                if (t < 0) t += n;
                out[j] += c * x[t];
            }
        }
    }
}

/* pz-function: pz_ilc_update (needs: pz_ilc_fir) */
/* After a period: u_ff <- Q (u_ff + L e), periodic (ilc.ilc_update). q: 2 nq + 1 taps (q[i]
 * weighs e[j - nq + i]); l: lb + la + 1 taps (l[i] weighs e[j - lb + i], V/m). u_ff (V) and
 * e (m) hold the n values of the period; e is the work buffer (u_ff + L e afterwards). */
static void pz_ilc_update(const pz_real *q, long nq, const pz_real *l, long lb, long la,
                          pz_real *u_ff, pz_real *e, long n)
{
    long j;
    pz_ilc_fir(l, lb + la + 1, lb, e, u_ff, n);
    for (j = 0; j < n; j++) e[j] = u_ff[j];
    for (j = 0; j < n; j++) u_ff[j] = PZ_R(0.0);
    pz_ilc_fir(q, 2 * nq + 1, nq, e, u_ff, n);
}
