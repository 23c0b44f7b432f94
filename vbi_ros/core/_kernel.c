/*
 * C kernel of the fast path: many coupled Newmark steps in one compiled call.
 *
 * Plain C99, no Python C API: built at install time as a shared library (setup.py, extension
 * vbi_ros.core._kernel_c) and called through ctypes by vbi_ros/core/kernel.py, which checks
 * every array (dtype float64 / int64 / bool, C-contiguous, shapes) before the call;
 * vbi_advance_coupled checks the index values itself. Compiled with -O2 -ffp-contract=off:
 * IEEE double arithmetic in the order written here, no reassociation (never -ffast-math), and
 * no fused multiply-add except the explicit ones of the banded solve, which mirror the numba
 * kernel's fastmath={"contract"} there (see band_solve below): the results are bit for bit the
 * numba kernel's.
 *
 * The algorithm and its loop order are those of the numba kernel vbi_ros/core/_kernel_numba.py
 * (the documented, verified one), line for line. It solves exactly the equations of
 * ReferenceSolver (see the docstring of vbi_ros.core.step_solvers), condensed onto the beam:
 *
 * - the beam matrix A0 = K_b + a0·M_b + a1·C_b is constant: its banded Cholesky factor is
 *   given as A0 = ŨᵀD²Ũ (see band_solve), and M_b, C_b by diagonals (see band_matvec2) for
 *   the right-hand side;
 * - the vehicle block A_vv = K_v + a0·M_v + a1·C_v is constant and block diagonal: its
 *   inverse is given, together with S = R A_vv⁻¹ Rᵀ over all wheels (W × W);
 * - the m wheels on the beam make a rank-m change of the condensed beam matrix,
 *   A0 + N (I − D_α S) Gᵀ (N: Hermite rows, g_k = α_k N_k + c_t v N'_k, α = k_t + a1 c_t),
 *   solved by the Sherman–Morrison–Woodbury identity. The m × m matrix Gᵀ A0⁻¹ N is read
 *   from the dense A0⁻¹ when one is given, otherwise it comes from m banded solves; the beam
 *   solution itself always takes two banded solves, so a step costs O(n_free + m³).
 *
 * Vectors over the beam's free DOFs carry one extra slot (index n_free) for the fixed DOFs of
 * the contact rows; it is kept at zero. Matrices over the vehicle DOFs are block diagonal,
 * the blocks given by veh_off; wheel_veh is the vehicle of each wheel and rows (W × n_v) the
 * wheel rows in global vehicle columns.
 *
 * All matrices are row-major (C-contiguous numpy arrays): a[i, j] is a[i * n_cols + j].
 */

#include <math.h>
#include <stdint.h>
#include <stdlib.h>

#if defined(_WIN32)
#define VBI_EXPORT __declspec(dllexport)
#else
#define VBI_EXPORT __attribute__((visibility("default")))
#endif

/* Version of the C interface; kernel.py refuses a library with another one (a stale build). */
#define VBI_KERNEL_ABI 1

/* SHA-256 of this file, given by setup.py at build time; kernel.py compares it with the
 * _kernel.c next to it and does not use a library built from another source. */
#ifndef VBI_KERNEL_SOURCE_SHA256
#define VBI_KERNEL_SOURCE_SHA256 "unknown"
#endif

VBI_EXPORT int64_t vbi_kernel_abi(void) { return VBI_KERNEL_ABI; }

VBI_EXPORT const char *vbi_kernel_source_sha256(void) { return VBI_KERNEL_SOURCE_SHA256; }

/*
 * Solve A x = b in place on b[:n] for A = ŨᵀD²Ũ (Ũ unit upper triangular, band p).
 *
 * fwd[j, k] = Ũ[j − p + k, j] (column j above the diagonal), bwd[i, k] = Ũ[i, i + 1 + k]
 * (row i right of the diagonal), both (n, p) and zero where the index leaves the matrix;
 * inv_d2 = 1/D². The nearest neighbour's term is subtracted last, so each row adds one
 * multiply-subtract to the dependency chain; for p = 3 (the beam's band) the last three values
 * are kept in registers.
 *
 * Rounding. The numba kernel compiles this function (only this one) with
 * fastmath={"contract"}: LLVM then fuses every t − a·b into one fused multiply-add (a single
 * rounding) on a CPU that has FMA, and computes a·b and the subtraction separately on one that
 * has not. The same two variants are written out here, FMS(t, a, b) = fma(−a, b, t) or
 * t − a·b, and vbi_band_solve picks the one numba would take on the running CPU, so that the
 * results are bit for bit those of the numba kernel. Nothing else is fused anywhere (the
 * library is compiled with -ffp-contract=off).
 */
#define BAND_SOLVE_BODY(FMS)                                                                  \
    int64_t i, j, k;                                                                          \
    if (p == 3) {                                                                             \
        double z1 = 0.0, z2 = 0.0, z3 = 0.0; /* values of rows j − 1, j − 2, j − 3 */       \
        for (j = 0; j < n; j++) {                                                             \
            const double *f = fwd + 3 * j;                                                    \
            double t = FMS(FMS(b[j], f[0], z3), f[1], z2); /* b[j] − f0·z3 − f1·z2 */         \
            t = FMS(t, f[2], z1);                                                             \
            z3 = z2;                                                                          \
            z2 = z1;                                                                          \
            z1 = t;                                                                           \
            b[j] = t * inv_d2[j];                                                             \
        }                                                                                     \
        z1 = z2 = z3 = 0.0; /* rows i + 1, i + 2, i + 3 */                                    \
        for (i = n - 1; i >= 0; i--) {                                                        \
            const double *g = bwd + 3 * i;                                                    \
            double t = FMS(FMS(b[i], g[2], z3), g[1], z2); /* b[i] − g2·z3 − g1·z2 */         \
            t = FMS(t, g[0], z1);                                                             \
            z3 = z2;                                                                          \
            z2 = z1;                                                                          \
            z1 = t;                                                                           \
            b[i] = t;                                                                         \
        }                                                                                     \
        return;                                                                               \
    }                                                                                         \
    for (j = 0; j < n; j++) {                                                                 \
        double t = b[j];                                                                      \
        for (k = (p - j > 0 ? p - j : 0); k < p; k++)                                         \
            t = FMS(t, fwd[j * p + k], b[j - p + k]);                                         \
        b[j] = t;                                                                             \
    }                                                                                         \
    for (i = 0; i < n; i++)                                                                   \
        b[i] *= inv_d2[i];                                                                    \
    for (i = n - 1; i >= 0; i--) {                                                            \
        double t = b[i];                                                                      \
        int64_t kmax = (p < n - 1 - i ? p : n - 1 - i);                                       \
        for (k = kmax - 1; k >= 0; k--)                                                       \
            t = FMS(t, bwd[i * p + k], b[i + 1 + k]);                                         \
        b[i] = t;                                                                             \
    }

#define FMS_SEPARATE(t, a, b) ((t) - (a) * (b))
#define FMS_FUSED(t, a, b) fma(-(a), (b), (t))

#if defined(__GNUC__) && (defined(__x86_64__) || defined(__i386__))
/* x86: FMA only on some CPUs; the fused variant is compiled for them and chosen at run time. */
#define VBI_FMA_RUNTIME 1
#define VBI_FMA_TARGET __attribute__((target("fma")))
#elif defined(__ARM_FEATURE_FMA) || defined(__aarch64__)
/* AArch64: every CPU has FMA (numba contracts there too). */
#define VBI_FMA_ALWAYS 1
#define VBI_FMA_TARGET
#endif

static void band_solve_separate(const double *fwd, const double *bwd, const double *inv_d2,
                                int64_t n, int64_t p, double *b)
{
    BAND_SOLVE_BODY(FMS_SEPARATE)
}

#if defined(VBI_FMA_RUNTIME) || defined(VBI_FMA_ALWAYS)
VBI_FMA_TARGET static void band_solve_fused(const double *fwd, const double *bwd,
                                            const double *inv_d2, int64_t n, int64_t p, double *b)
{
    BAND_SOLVE_BODY(FMS_FUSED)
}
#endif

/* The variant without fused operations, whatever the CPU (for tests: what numba computes on a
 * CPU without FMA). */
VBI_EXPORT void vbi_band_solve_separate(const double *fwd, const double *bwd,
                                        const double *inv_d2, int64_t n, int64_t p, double *b)
{
    band_solve_separate(fwd, bwd, inv_d2, n, p, b);
}

/* 1 if vbi_band_solve takes the fused variant on this CPU (what numba's contract does). */
VBI_EXPORT int vbi_band_solve_fused(void)
{
#if defined(VBI_FMA_ALWAYS)
    return 1;
#elif defined(VBI_FMA_RUNTIME)
    return __builtin_cpu_supports("fma") ? 1 : 0;
#else
    return 0;
#endif
}

VBI_EXPORT void vbi_band_solve(const double *fwd, const double *bwd, const double *inv_d2,
                               int64_t n, int64_t p, double *b)
{
#if defined(VBI_FMA_ALWAYS)
    band_solve_fused(fwd, bwd, inv_d2, n, p, b);
#else
#if defined(VBI_FMA_RUNTIME)
    if (__builtin_cpu_supports("fma")) {
        band_solve_fused(fwd, bwd, inv_d2, n, p, b);
        return;
    }
#endif
    band_solve_separate(fwd, bwd, inv_d2, n, p, b);
#endif
}

/* vbi_band_solve on every row of b (n_cases rows of stride ld >= n), in place. */
VBI_EXPORT void vbi_band_solve_rows(const double *fwd, const double *bwd, const double *inv_d2,
                                    int64_t n, int64_t p, double *b, int64_t n_cases, int64_t ld)
{
    int64_t r;
    for (r = 0; r < n_cases; r++)
        vbi_band_solve(fwd, bwd, inv_d2, n, p, b + r * ld);
}

/*
 * y[:n] = M x + C z for symmetric banded M, C stored by diagonals, m_diag[k, i] = M[i, i + k]
 * (both (w, n), k ≤ p = w − 1, i < n − k); each pass is a plain vector loop.
 */
VBI_EXPORT void vbi_band_matvec2(const double *m_diag, const double *x, const double *c_diag,
                                 const double *z, double *y, int64_t w, int64_t n)
{
    int64_t i, k;
    const double *m0 = m_diag, *c0 = c_diag;
    for (i = 0; i < n; i++)
        y[i] = m0[i] * x[i] + c0[i] * z[i];
    for (k = 1; k < w; k++) {
        const double *mk = m_diag + k * n, *ck = c_diag + k * n;
        for (i = 0; i < n - k; i++)
            y[i] += mk[i] * x[i + k] + ck[i] * z[i + k];
        for (i = 0; i < n - k; i++)
            y[i + k] += mk[i] * x[i] + ck[i] * z[i];
    }
}

/*
 * Solve a[:m, :m] x = b[:m] in place (Gaussian elimination, partial pivoting); a has row
 * stride lda >= m.
 */
VBI_EXPORT void vbi_dense_solve(double *a, int64_t lda, double *b, int64_t m)
{
    int64_t c, r, k, piv;
    double big, tmp, inv, f, s;
    for (c = 0; c < m; c++) {
        piv = c;
        big = fabs(a[c * lda + c]);
        for (r = c + 1; r < m; r++) {
            if (fabs(a[r * lda + c]) > big) {
                big = fabs(a[r * lda + c]);
                piv = r;
            }
        }
        if (piv != c) {
            for (k = c; k < m; k++) {
                tmp = a[c * lda + k];
                a[c * lda + k] = a[piv * lda + k];
                a[piv * lda + k] = tmp;
            }
            tmp = b[c];
            b[c] = b[piv];
            b[piv] = tmp;
        }
        inv = 1.0 / a[c * lda + c];
        for (r = c + 1; r < m; r++) {
            f = a[r * lda + c] * inv;
            if (f != 0.0) {
                for (k = c + 1; k < m; k++)
                    a[r * lda + k] -= f * a[c * lda + k];
                b[r] -= f * b[c];
            }
        }
    }
    for (c = m - 1; c >= 0; c--) {
        s = b[c];
        for (k = c + 1; k < m; k++)
            s -= a[c * lda + k] * b[k];
        b[c] = s / a[c * lda + c];
    }
}

/* y (+)= mat x for a block-diagonal mat (nv × nv) with blocks veh_off (n_veh + 1). */
static void block_matvec(const double *mat, int64_t nv, const double *x, double *y,
                         const int64_t *veh_off, int64_t n_veh, int accumulate)
{
    int64_t iv, r, c;
    for (iv = 0; iv < n_veh; iv++) {
        int64_t lo = veh_off[iv], hi = veh_off[iv + 1];
        for (r = lo; r < hi; r++) {
            double s = 0.0;
            for (c = lo; c < hi; c++)
                s += mat[r * nv + c] * x[c];
            y[r] = accumulate ? y[r] + s : s;
        }
    }
}

/*
 * Advance n_steps steps; see the header comment.
 *
 * Sizes: nb beam free DOFs, p the band of the factor (fwd, bwd: nb × p), w_diag the number of
 * stored diagonals of M_b, C_b (w_diag × nb), a0_inv nb × nb or NULL (no dense A0⁻¹),
 * n_veh vehicles (veh_off: n_veh + 1), nv vehicle DOFs, n_w wheels.
 *
 * Per step s and wheel w: on[s, w] on-beam flag, dofs[s, w] (4,) free-DOF indices
 * (n_free = fixed), shape/slope (4,) N and dN/dx, h/hd profile height and rate, vs signed
 * coupling speed. nm = Newmark (a0, ..., a7). interaction = 0 is the moving-load mode:
 * vehicles ride on the rigid profile and their tyre forces at the end of the step load the
 * beam. The state arrays (u_b, v_b, a_b, q, qd, qdd) are updated in place; the outputs get the
 * state after every step and the tyre forces (positive pressing). Returns −1, or the index of
 * the first step whose state is not finite (the outputs and the state then hold that step and
 * the rest is not done). Nothing is done, and the return value is an error, if an index array
 * is out of range: −3 veh_off not non-decreasing in [0, nv], −4 wheel_veh not in [0, n_veh),
 * −5 dofs not in [0, nb]; −2 if the work space could not be allocated.
 */
VBI_EXPORT int64_t vbi_advance_coupled(
    int64_t n_steps, int64_t nb, int64_t p, int64_t w_diag, int64_t n_veh, int64_t nv,
    int64_t n_w,
    const double *fwd, const double *bwd, const double *inv_d2,
    const double *mass_d, const double *damp_d, const double *a0_inv,
    const int64_t *veh_off, const int64_t *wheel_veh, const double *rows,
    const double *av_inv, const double *veh_mass, const double *veh_damp,
    const double *kt, const double *ct, const double *p_static, const double *s_all,
    const unsigned char *on, const int64_t *dofs, const double *shape, const double *slope,
    const double *h, const double *hd, const double *vs,
    const double *nm, int include_slope, int interaction,
    double *u_b, double *v_b, double *a_b, double *q, double *qd, double *qdd,
    double *out_ub, double *out_vb, double *out_ab,
    double *out_q, double *out_qd, double *out_qdd, double *out_f)
{
    const double a0 = nm[0], a1 = nm[1], a2 = nm[2], a3 = nm[3];
    const double a4 = nm[4], a5 = nm[5], a6 = nm[6], a7 = nm[7];
    const int dense = a0_inv != NULL;
    int64_t s, i, j, k, ll, r, c, w, m;
    /* Work space, zeroed as numpy.zeros in the numba kernel: 6 vectors of nb + 1 (ab_ ... zcol),
     * 5 of nv (av ... qn), 4 of n_w (load ... corr), g (n_w × 4), gtz and mat (n_w × n_w). */
    size_t n_doubles = 6 * (size_t)(nb + 1) + 5 * (size_t)nv + 8 * (size_t)n_w
                       + 2 * (size_t)n_w * (size_t)n_w;
    double *work;
    int64_t *idx;
    double *ab_, *bb_, *rhs, *ub_new, *vb_ext, *zcol, *av, *bv, *rv, *avrv, *qn;
    double *load, *alpha, *g, *gty, *corr, *gtz, *mat;
    int64_t result = -1;
    /* Index checks first (the wrapper checks shapes, this the values): no access out of range. */
    if (n_veh < 0 || veh_off[0] < 0)
        return -3;
    for (i = 0; i < n_veh; i++)
        if (veh_off[i + 1] < veh_off[i] || veh_off[i + 1] > nv)
            return -3;
    for (w = 0; w < n_w; w++)
        if (wheel_veh[w] < 0 || wheel_veh[w] >= n_veh)
            return -4;
    for (i = 0; i < n_steps * n_w * 4; i++)
        if (dofs[i] < 0 || dofs[i] > nb)
            return -5;
    work = (double *)calloc(n_doubles + 1, sizeof(double));
    idx = (int64_t *)calloc((size_t)n_w + 1, sizeof(int64_t));
    if (work == NULL || idx == NULL) {
        free(work);
        free(idx);
        return -2;
    }
    ab_ = work;
    bb_ = ab_ + (nb + 1);
    rhs = bb_ + (nb + 1);
    ub_new = rhs + (nb + 1);
    vb_ext = ub_new + (nb + 1);
    zcol = vb_ext + (nb + 1);
    av = zcol + (nb + 1);
    bv = av + nv;
    rv = bv + nv;
    avrv = rv + nv;
    qn = avrv + nv;
    load = qn + nv;
    alpha = load + n_w;
    gty = alpha + n_w;
    corr = gty + n_w;
    g = corr + n_w;      /* (n_w, 4) */
    gtz = g + 4 * n_w;   /* (n_w, n_w) */
    mat = gtz + n_w * n_w; /* (n_w, n_w) */

#define AT2(a, i0, i1, n1) (a)[(i0) * (n1) + (i1)]
#define SW(i0, i1) ((i0) * n_w + (i1))                 /* [s, w] of an (n_steps, n_w) array */
#define SWJ(i0, i1, i2) (((i0) * n_w + (i1)) * 4 + (i2)) /* [s, w, j] of (n_steps, n_w, 4) */

    /* Newmark predictors Â, B̂ of the beam (then updated with the state, step by step). */
    for (i = 0; i < nb; i++) {
        ab_[i] = a0 * u_b[i] + a2 * v_b[i] + a3 * a_b[i];
        bb_[i] = a1 * u_b[i] + a4 * v_b[i] + a5 * a_b[i];
    }
    for (s = 0; s < n_steps; s++) {
        double check;
        for (i = 0; i < nv; i++) {
            av[i] = a0 * q[i] + a2 * qd[i] + a3 * qdd[i];
            bv[i] = a1 * q[i] + a4 * qd[i] + a5 * qdd[i];
        }
        /* Right-hand sides: M·Â + C·B̂ and the road loads r_kᵀ(k_t h + c_t ḣ) of every wheel. */
        vbi_band_matvec2(mass_d, ab_, damp_d, bb_, rhs, w_diag, nb);
        rhs[nb] = 0.0;
        block_matvec(veh_mass, nv, av, rv, veh_off, n_veh, 0);
        block_matvec(veh_damp, nv, bv, rv, veh_off, n_veh, 1);
        for (w = 0; w < n_w; w++) {
            int64_t iv = wheel_veh[w];
            load[w] = kt[w] * h[SW(s, w)] + ct[w] * hd[SW(s, w)];
            for (c = veh_off[iv]; c < veh_off[iv + 1]; c++)
                rv[c] += AT2(rows, w, c, nv) * load[w];
        }
        /* Wheels on the beam: loads, the coupling part of C·B̂, and the Woodbury factors. */
        m = 0;
        if (interaction) {
            for (w = 0; w < n_w; w++) {
                int64_t iv, lo, hi;
                double n_bhat, r_bhat, coef, al, be;
                if (!on[SW(s, w)])
                    continue;
                iv = wheel_veh[w];
                lo = veh_off[iv];
                hi = veh_off[iv + 1];
                n_bhat = 0.0;
                for (j = 0; j < 4; j++)
                    n_bhat += shape[SWJ(s, w, j)] * bb_[dofs[SWJ(s, w, j)]];
                r_bhat = 0.0;
                for (c = lo; c < hi; c++)
                    r_bhat += AT2(rows, w, c, nv) * bv[c];
                coef = ct[w] * (n_bhat - r_bhat) - p_static[w] - load[w];
                for (j = 0; j < 4; j++)
                    rhs[dofs[SWJ(s, w, j)]] += shape[SWJ(s, w, j)] * coef;
                for (c = lo; c < hi; c++)
                    rv[c] -= AT2(rows, w, c, nv) * (ct[w] * n_bhat);
                al = kt[w] + a1 * ct[w];
                be = include_slope ? ct[w] * vs[SW(s, w)] : 0.0;
                for (j = 0; j < 4; j++)
                    g[m * 4 + j] = al * shape[SWJ(s, w, j)] + be * slope[SWJ(s, w, j)];
                alpha[m] = al;
                idx[m] = w;
                m++;
            }
        }
        /* Vehicles condensed onto the beam: + N_k α_k r_k A_vv⁻¹ R_v. */
        block_matvec(av_inv, nv, rv, avrv, veh_off, n_veh, 0);
        for (k = 0; k < m; k++) {
            int64_t wk = idx[k], iv = wheel_veh[wk];
            double cl = 0.0;
            for (c = veh_off[iv]; c < veh_off[iv + 1]; c++)
                cl += AT2(rows, wk, c, nv) * avrv[c];
            cl *= alpha[k];
            for (j = 0; j < 4; j++)
                rhs[dofs[SWJ(s, wk, j)]] += shape[SWJ(s, wk, j)] * cl;
        }
        rhs[nb] = 0.0;
        if (interaction) {
            for (i = 0; i < nb; i++)
                ub_new[i] = rhs[i];
            vbi_band_solve(fwd, bwd, inv_d2, nb, p, ub_new);
            ub_new[nb] = 0.0;
        }
        if (m > 0) {
            /* Woodbury: u_b = A0⁻¹(b − N·corr) with y = A0⁻¹b (now in ub_new),
             * corr = (I + VᵀZ)⁻¹ Vᵀy, Vᵀ = (I − D_α S)Gᵀ, Z = A0⁻¹N. */
            for (k = 0; k < m; k++) {
                int64_t wk = idx[k];
                double acc = 0.0;
                for (j = 0; j < 4; j++)
                    acc += g[k * 4 + j] * ub_new[dofs[SWJ(s, wk, j)]];
                gty[k] = acc;
            }
            if (dense) {
                for (k = 0; k < m; k++) {
                    int64_t wk = idx[k];
                    for (ll = 0; ll < m; ll++) {
                        int64_t wl = idx[ll];
                        double acc = 0.0;
                        for (i = 0; i < 4; i++) {
                            int64_t di = dofs[SWJ(s, wk, i)];
                            if (di == nb)
                                continue;
                            for (j = 0; j < 4; j++) {
                                int64_t dj = dofs[SWJ(s, wl, j)];
                                if (dj != nb)
                                    acc += g[k * 4 + i] * shape[SWJ(s, wl, j)] * AT2(a0_inv, di, dj, nb);
                            }
                        }
                        gtz[k * n_w + ll] = acc;
                    }
                }
            } else {
                for (ll = 0; ll < m; ll++) {
                    int64_t wl = idx[ll];
                    for (i = 0; i < nb + 1; i++)
                        zcol[i] = 0.0;
                    for (j = 0; j < 4; j++)
                        zcol[dofs[SWJ(s, wl, j)]] += shape[SWJ(s, wl, j)];
                    vbi_band_solve(fwd, bwd, inv_d2, nb, p, zcol);
                    zcol[nb] = 0.0;
                    for (k = 0; k < m; k++) {
                        int64_t wk = idx[k];
                        double acc = 0.0;
                        for (j = 0; j < 4; j++)
                            acc += g[k * 4 + j] * zcol[dofs[SWJ(s, wk, j)]];
                        gtz[k * n_w + ll] = acc;
                    }
                }
            }
            for (k = 0; k < m; k++) {
                int64_t wk = idx[k];
                double acc = gty[k];
                for (ll = 0; ll < m; ll++)
                    acc -= alpha[k] * s_all[SW(wk, idx[ll])] * gty[ll];
                corr[k] = acc;
                for (ll = 0; ll < m; ll++) {
                    acc = gtz[k * n_w + ll];
                    for (r = 0; r < m; r++)
                        acc -= alpha[k] * s_all[SW(wk, idx[r])] * gtz[r * n_w + ll];
                    mat[k * n_w + ll] = acc + (k == ll ? 1.0 : 0.0);
                }
            }
            vbi_dense_solve(mat, n_w, corr, m);
            /* u_b = A0⁻¹(b − N·corr). */
            for (k = 0; k < m; k++) {
                int64_t wk = idx[k];
                for (j = 0; j < 4; j++)
                    rhs[dofs[SWJ(s, wk, j)]] -= shape[SWJ(s, wk, j)] * corr[k];
            }
            for (i = 0; i < nb; i++)
                ub_new[i] = rhs[i];
            vbi_band_solve(fwd, bwd, inv_d2, nb, p, ub_new);
            ub_new[nb] = 0.0;
        }
        /* Vehicles: u_v = A_vv⁻¹(R_v + Σ r_kᵀ g_kᵀ u_b). */
        for (k = 0; k < m; k++) {
            int64_t wk = idx[k], iv = wheel_veh[wk];
            double gu = 0.0;
            for (j = 0; j < 4; j++)
                gu += g[k * 4 + j] * ub_new[dofs[SWJ(s, wk, j)]];
            for (c = veh_off[iv]; c < veh_off[iv + 1]; c++)
                rv[c] += AT2(rows, wk, c, nv) * gu;
        }
        block_matvec(av_inv, nv, rv, qn, veh_off, n_veh, 0);
        for (i = 0; i < nv; i++) {
            double an = a0 * (qn[i] - q[i]) - a2 * qd[i] - a3 * qdd[i];
            qd[i] = qd[i] + a6 * qdd[i] + a7 * an;
            qdd[i] = an;
            q[i] = qn[i];
        }
        if (!interaction) {
            /* Moving loads: tyre forces on the rigid road at the end of the step. */
            for (i = 0; i < nb; i++)
                ub_new[i] = rhs[i];
            for (w = 0; w < n_w; w++) {
                int64_t iv = wheel_veh[w];
                double rq = 0.0, rqd = 0.0, f;
                for (c = veh_off[iv]; c < veh_off[iv + 1]; c++) {
                    rq += AT2(rows, w, c, nv) * q[c];
                    rqd += AT2(rows, w, c, nv) * qd[c];
                }
                f = p_static[w] - kt[w] * (rq - h[SW(s, w)]) - ct[w] * (rqd - hd[SW(s, w)]);
                out_f[SW(s, w)] = f;
                if (on[SW(s, w)]) {
                    for (j = 0; j < 4; j++)
                        ub_new[dofs[SWJ(s, w, j)]] -= shape[SWJ(s, w, j)] * f;
                }
            }
            vbi_band_solve(fwd, bwd, inv_d2, nb, p, ub_new);
            ub_new[nb] = 0.0;
        }
        /* Newmark update of the beam, outputs, and the next step's predictors. */
        check = 0.0;
        for (i = 0; i < nb; i++) {
            double un = ub_new[i];
            double an = a0 * (un - u_b[i]) - a2 * v_b[i] - a3 * a_b[i];
            double vn = v_b[i] + a6 * a_b[i] + a7 * an;
            u_b[i] = un;
            v_b[i] = vn;
            a_b[i] = an;
            vb_ext[i] = vn;
            out_ub[s * nb + i] = un;
            out_vb[s * nb + i] = vn;
            out_ab[s * nb + i] = an;
            ab_[i] = a0 * un + a2 * vn + a3 * an;
            bb_[i] = a1 * un + a4 * vn + a5 * an;
            check += un;
        }
        for (i = 0; i < nv; i++) {
            out_q[s * nv + i] = q[i];
            out_qd[s * nv + i] = qd[i];
            out_qdd[s * nv + i] = qdd[i];
            check += q[i];
        }
        if (interaction) {
            /* f = P − k_t(r·q − z) − c_t(r·q̇ − ż), z = h + N·w, ż = ḣ + N·ẇ + v N'·w. */
            for (w = 0; w < n_w; w++) {
                int64_t iv = wheel_veh[w];
                double rq = 0.0, rqd = 0.0, z, zd;
                for (c = veh_off[iv]; c < veh_off[iv + 1]; c++) {
                    rq += AT2(rows, w, c, nv) * q[c];
                    rqd += AT2(rows, w, c, nv) * qd[c];
                }
                z = h[SW(s, w)];
                zd = hd[SW(s, w)];
                if (on[SW(s, w)]) {
                    double wz = 0.0, wzd = 0.0, sz = 0.0;
                    for (j = 0; j < 4; j++) {
                        int64_t d = dofs[SWJ(s, w, j)];
                        wz += shape[SWJ(s, w, j)] * ub_new[d];
                        wzd += shape[SWJ(s, w, j)] * vb_ext[d];
                        sz += slope[SWJ(s, w, j)] * ub_new[d];
                    }
                    z += wz;
                    zd += wzd;
                    if (include_slope)
                        zd += vs[SW(s, w)] * sz;
                }
                out_f[SW(s, w)] = p_static[w] - kt[w] * (rq - z) - ct[w] * (rqd - zd);
            }
        }
        if (!isfinite(check)) { /* a NaN or inf anywhere in u_b or q (or overflow) */
            result = s;
            break;
        }
    }
#undef AT2
#undef SW
#undef SWJ
    free(work);
    free(idx);
    return result;
}
