/* The hand-folded, branch-free koala_fb kernel: the limit `fbdsl bench` measures the
   generated koala_fb_step_batch against (single thread, same compiler flags, one run).

   Written by hand from rules/koala_fb.rules: one loop straight over the caller's columns
   (restrict, no block copies), every membership a chain of selects over values computed
   unconditionally, the edges a set can never reach left out, the centroid sums in the
   generated code's order.  It computes exactly what the reference computes, operation for
   operation (bench checks its results equal the generated batch's bit for bit), so the
   ratio measures only what the generator's structure costs.  Not part of the library. */
#include <stddef.h>

#define SAN01(v) sel01(v)
static double sel01(double x)
{
    const double y = x != x ? 1.0 : x;
    const double t = y > 1.0 ? 1.0 : y;
    return y < 0.0 ? 0.0 : t;
}

static double near(double x, double a, double b)
{
    double r = (b - x) / (b - a);
    r = x >= b ? 0.0 : r;
    return x <= a ? 1.0 : r;
}

static double tri(double x, double a, double b, double c)
{
    const double up = (x - a) / (b - a);
    double r = (c - x) / (c - b);
    r = x == b ? 1.0 : r;
    r = x < b ? up : r;
    r = x > c ? 0.0 : r;
    return x < a ? 0.0 : r;
}

static double tri_vs(double x)          /* triangle(0, 0, 30): no rising edge */
{
    double r = (30.0 - x) / 30.0;
    r = x == 0.0 ? 1.0 : r;
    r = x > 30.0 ? 0.0 : r;
    return x < 0.0 ? 0.0 : r;
}

static double tri_vb(double x)          /* triangle(90, 180, 180): no falling edge */
{
    const double up = (x - 90.0) / 90.0;
    double r = x;
    r = x == 180.0 ? 1.0 : r;
    r = x < 180.0 ? up : r;
    r = x > 180.0 ? 0.0 : r;
    return x < 90.0 ? 0.0 : r;
}

static double side(double p)            /* sanitize(max(p, 0), 0, 0, 180) */
{
    const double m = 0.0 > p ? 0.0 : p;
    const double t = m > 180.0 ? 180.0 : m;
    return m < 0.0 ? 0.0 : t;
}

static double clamp500(double x)
{
    const double t = x > 500.0 ? 500.0 : x;
    return x < -500.0 ? -500.0 : t;
}

/* The NEAR shoulders of sensors 0..7 (L and R alike). */
static const double NA[8] = {0x1.32843829ee352p-1, 0x1.306cbf1d28f6fp-1, 0x1.2d0486ba42fa5p-1,
                             0x1.09560ae65d032p-1, 0x1.51eb851eb851fp-2, 0x1.51eb851eb851fp-2,
                             0x1.03c8def3b40b3p-3, 0x1.eb851eb851ebbp-5};
static const double NB[8] = {0x1.fedc5d9b37adep-1, 0x1.fb5fe930999bap-1, 0x1.f5b235e11a4bep-1,
                             0x1.ba3a122a9b054p-1, 0x1.199999999999ap-1, 0x1.199999999999ap-1,
                             0.5, 0.5};

/* The loop over restrict parameters (GCC honours restrict on parameters only). */
static void kernel(size_t n,
                   const double *restrict L0, const double *restrict L1,
                   const double *restrict L2, const double *restrict L3,
                   const double *restrict L4, const double *restrict L5,
                   const double *restrict L6, const double *restrict L7,
                   const double *restrict R0, const double *restrict R1,
                   const double *restrict R2, const double *restrict R3,
                   const double *restrict R4, const double *restrict R5,
                   const double *restrict R6, const double *restrict R7,
                   const double *restrict PHI, double *restrict VL, double *restrict VR)
{
    size_t i;
    for (i = 0; i < n; ++i) {
        const double l0 = near(SAN01(L0[i]), NA[0], NB[0]), r0 = near(SAN01(R0[i]), NA[0], NB[0]);
        const double l1 = near(SAN01(L1[i]), NA[1], NB[1]), r1 = near(SAN01(R1[i]), NA[1], NB[1]);
        const double l2 = near(SAN01(L2[i]), NA[2], NB[2]), r2 = near(SAN01(R2[i]), NA[2], NB[2]);
        const double l3 = near(SAN01(L3[i]), NA[3], NB[3]), r3 = near(SAN01(R3[i]), NA[3], NB[3]);
        const double l4 = near(SAN01(L4[i]), NA[4], NB[4]), r4 = near(SAN01(R4[i]), NA[4], NB[4]);
        const double l5 = near(SAN01(L5[i]), NA[5], NB[5]), r5 = near(SAN01(R5[i]), NA[5], NB[5]);
        const double l6 = near(SAN01(L6[i]), NA[6], NB[6]), r6 = near(SAN01(R6[i]), NA[6], NB[6]);
        const double l7 = near(SAN01(L7[i]), NA[7], NB[7]), r7 = near(SAN01(R7[i]), NA[7], NB[7]);
        const double p0 = PHI[i];
        const double py = p0 != p0 ? 0.0 : p0;
        const double pt = py > 180.0 ? 180.0 : py;
        const double phi = py < -180.0 ? -180.0 : pt;
        const double pl = side(phi), pr = side(-phi);
        const double lvs = tri_vs(pl), ls = tri(pl, 0.0, 30.0, 90.0);
        const double lb = tri(pl, 30.0, 90.0, 180.0), lvb = tri_vb(pl);
        const double rvs = tri_vs(pr), rs = tri(pr, 0.0, 30.0, 90.0);
        const double rb = tri(pr, 30.0, 90.0, 180.0), rvb = tri_vb(pr);
        double num = 0.0, den = 0.0, q;
        num += r0 * -1650.0; den += r0 * 15.0;
        num += r1 * -1650.0; den += r1 * 15.0;
        num += r2 * -1650.0; den += r2 * 15.0;
        num += r3 * -1650.0; den += r3 * 15.0;
        num += r4 * -2700.0; den += r4 * 30.0;
        num += r5 * -2250.0; den += r5 * 45.0;
        num += r6 * -2250.0; den += r6 * 45.0;
        num += l7 * 225.0; den += l7 * 15.0;
        num += rvs * 0.0; den += rvs * 15.0;
        num += rs * 225.0; den += rs * 15.0;
        num += rb * 787.5; den += rb * 22.5;
        num += rvb * 750.0; den += rvb * 15.0;
        q = num / den;
        VL[i] = clamp500(60.0 + (den != 0.0 ? q : 0.0));
        num = 0.0;
        den = 0.0;
        num += l0 * -1650.0; den += l0 * 15.0;
        num += l1 * -1650.0; den += l1 * 15.0;
        num += l2 * -1650.0; den += l2 * 15.0;
        num += l3 * -1650.0; den += l3 * 15.0;
        num += l4 * -2700.0; den += l4 * 30.0;
        num += l5 * -2250.0; den += l5 * 45.0;
        num += l6 * -2250.0; den += l6 * 45.0;
        num += r7 * 225.0; den += r7 * 15.0;
        num += lvs * 0.0; den += lvs * 15.0;
        num += ls * 225.0; den += ls * 15.0;
        num += lb * 787.5; den += lb * 22.5;
        num += lvb * 750.0; den += lvb * 15.0;
        q = num / den;
        VR[i] = clamp500(60.0 + (den != 0.0 ? q : 0.0));
    }
}

/* in[0..7] = L0..L7, in[8..15] = R0..R7, in[16] = phi; out[0] = v_left, out[1] = v_right. */
void koala_fb_limit(size_t n, const double *const *in, double *const *out)
{
    kernel(n, in[0], in[1], in[2], in[3], in[4], in[5], in[6], in[7], in[8], in[9], in[10],
           in[11], in[12], in[13], in[14], in[15], in[16], out[0], out[1]);
}
