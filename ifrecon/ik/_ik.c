/* The arithmetic of the differential-IK step, compiled once at install time.
 *
 * What ifrecon/ik/kernels.py documents, in C: the pose error and the SE(3) log and its
 * Jacobian, singular values (Jacobi), JParse (one-sided Jacobi SVD), the null-space
 * projector, the QP's terms, the exact box-QP active-set solve, the integration, the
 * kinematics of a frame on a chain of one-DoF joints, and the loops that track a whole
 * pose trajectory or measure a recorded joint trajectory without returning to Python.
 *
 * Conventions: matrices are row-major (C order), angles [rad], positions [m], dt [s].
 * Jacobians are "scaled": translational rows divided by the length scale L.
 * The step's working memory is one float64 buffer `w` laid out by ifrecon/ik/workspace.py,
 * which passes the offsets of its arrays (`layout`) with every call: the layout has one
 * definition, in Python.
 *
 * Only Python's stable buffer protocol is used (no NumPy headers): every array argument is
 * checked for its item type and size; ours must be C-contiguous, poses from Pinocchio (which
 * are column-major views) are read through their strides.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <stdint.h>
#include <string.h>

#define SOLVED 0
#define NOT_POSITIVE_DEFINITE 1
#define NOT_OPTIMAL 2
#define MAXN 32 /* joints */

/* ------------------------------------------------------------------ small helpers */
static double dmax(double a, double b) { return a > b ? a : b; }

/* Clear the upper halves of the vector registers (x86 `vzeroupper`) on a CPU with AVX.
 * A QP solver built for AVX-512 may return with them dirty (proxsuite's avx512 module uses
 * zmm registers and never issues vzeroupper); every SSE instruction after that, in this
 * module, in Pinocchio and in NumPy, then carries a false dependency on the register's upper
 * half, and the rest of the IK step (all but ProxQP's own calls) ran 1.4x as long on this
 * machine's Xeon: a whole step 23.3 us against 19.2 us on tools/bench_ik.py's singular path.
 * The phases that follow a solver call it first; it costs a cycle, and nothing without AVX. */
static void settle_vector_state(void)
{
#if (defined(__GNUC__) || defined(__clang__)) && (defined(__x86_64__) || defined(__i386__))
    static int avx = -1;
    if (avx < 0) {
        __builtin_cpu_init();
        avx = __builtin_cpu_supports("avx") ? 1 : 0;
    }
    if (avx) __asm__ volatile("vzeroupper" ::: "memory");
#endif
}
static double dmin(double a, double b) { return a < b ? a : b; }

static void matmul(const double *A, int ar, int ac, const double *B, int bc, double *out)
{
    for (int i = 0; i < ar; i++)
        for (int j = 0; j < bc; j++) {
            double s = 0.0;
            for (int k = 0; k < ac; k++) s += A[i * ac + k] * B[k * bc + j];
            out[i * bc + j] = s;
        }
}

/* Rotation vector [rad] of R (3x3) into out (3), through the quaternion (Shepperd). */
static void rotation_log(const double *R, double *out)
{
    double tr = R[0] + R[4] + R[8], w, x, y, z, f;
    if (tr >= R[0] && tr >= R[4] && tr >= R[8]) {
        w = 0.5 * sqrt(dmax(1.0 + tr, 0.0)); f = 0.25 / w;
        x = (R[7] - R[5]) * f; y = (R[2] - R[6]) * f; z = (R[3] - R[1]) * f;
    } else if (R[0] >= R[4] && R[0] >= R[8]) {
        x = 0.5 * sqrt(dmax(1.0 + 2.0 * R[0] - tr, 0.0)); f = 0.25 / x;
        w = (R[7] - R[5]) * f; y = (R[1] + R[3]) * f; z = (R[2] + R[6]) * f;
    } else if (R[4] >= R[8]) {
        y = 0.5 * sqrt(dmax(1.0 + 2.0 * R[4] - tr, 0.0)); f = 0.25 / y;
        w = (R[2] - R[6]) * f; x = (R[1] + R[3]) * f; z = (R[5] + R[7]) * f;
    } else {
        z = 0.5 * sqrt(dmax(1.0 + 2.0 * R[8] - tr, 0.0)); f = 0.25 / z;
        w = (R[3] - R[1]) * f; x = (R[2] + R[6]) * f; y = (R[5] + R[7]) * f;
    }
    if (w < 0.0) { w = -w; x = -x; y = -y; z = -z; }
    double s = sqrt(x * x + y * y + z * z);
    double k = s > 1e-12 ? 2.0 * atan2(s, w) / s : 2.0 / w;
    out[0] = k * x; out[1] = k * y; out[2] = k * z;
}

/* e[:3] = (tp - p) / L, e[3:] = log(tR R^T), world frame; work 3x3. */
static void pose_error(const double *p, const double *R, const double *tp, const double *tR,
                       double inv_length, double *e, double *work)
{
    for (int i = 0; i < 3; i++) {
        e[i] = (tp[i] - p[i]) * inv_length;
        for (int j = 0; j < 3; j++)
            work[i * 3 + j] = tR[i * 3] * R[j * 3] + tR[i * 3 + 1] * R[j * 3 + 1]
                              + tR[i * 3 + 2] * R[j * 3 + 2];
    }
    rotation_log(work, e + 3);
}

/* Modified Gram-Schmidt on the columns of square V (m x m). */
static void orthonormalize(double *V, int m)
{
    for (int j = 0; j < m; j++) {
        for (int i = 0; i < j; i++) {
            double d = 0.0;
            for (int k = 0; k < m; k++) d += V[k * m + i] * V[k * m + j];
            for (int k = 0; k < m; k++) V[k * m + j] -= d * V[k * m + i];
        }
        double d = 0.0;
        for (int k = 0; k < m; k++) d += V[k * m + j] * V[k * m + j];
        d = sqrt(d);
        for (int k = 0; k < m; k++) V[k * m + j] /= d;
    }
}

/* Diagonalise symmetric M (m x m) by cyclic Jacobi rotations, applied to V too. */
static int jacobi_sweeps(double *M, double *V, int m, double scale)
{
    int sweeps = 0;
    while (sweeps < 30) {
        double off = 0.0;
        for (int i = 0; i < m; i++)
            for (int j = i + 1; j < m; j++) off += M[i * m + j] * M[i * m + j];
        if (off <= 1e-28 * scale * scale) break;
        sweeps++;
        for (int i = 0; i < m - 1; i++)
            for (int j = i + 1; j < m; j++) {
                double aij = M[i * m + j];
                if (aij == 0.0) continue;
                double theta = (M[j * m + j] - M[i * m + i]) / (2.0 * aij);
                double t = (theta >= 0 ? 1.0 : -1.0) / (fabs(theta) + sqrt(theta * theta + 1));
                double c = 1.0 / sqrt(t * t + 1.0), sn = t * c;
                for (int k = 0; k < m; k++) {
                    double a = M[k * m + i], b = M[k * m + j];
                    M[k * m + i] = c * a - sn * b; M[k * m + j] = sn * a + c * b;
                }
                for (int k = 0; k < m; k++) {
                    double a = M[i * m + k], b = M[j * m + k];
                    M[i * m + k] = c * a - sn * b; M[j * m + k] = sn * a + c * b;
                }
                for (int k = 0; k < m; k++) {
                    double a = V[k * m + i], b = V[k * m + j];
                    V[k * m + i] = c * a - sn * b; V[k * m + j] = sn * a + c * b;
                }
            }
    }
    return sweeps;
}

/* Singular values of J (m x n, m <= n), largest first, warm-started from V (m x m). */
static int singular_values(const double *J, int m, int n, double *out, double *V, double *M,
                           double *B)
{
    orthonormalize(V, m);
    for (int i = 0; i < m; i++)
        for (int j = 0; j <= i; j++) {
            double t = 0.0;
            for (int k = 0; k < n; k++) t += J[i * n + k] * J[j * n + k];
            M[i * m + j] = t; M[j * m + i] = t;
        }
    matmul(M, m, m, V, m, B);
    double scale = 0.0;
    for (int i = 0; i < m; i++) {
        for (int j = 0; j < m; j++) {
            double t = 0.0;
            for (int k = 0; k < m; k++) t += V[k * m + i] * B[k * m + j];
            M[i * m + j] = t;
        }
        scale += M[i * m + i];
    }
    int sweeps = jacobi_sweeps(M, V, m, scale);
    for (int i = 0; i < m; i++) {
        double v = sqrt(dmax(M[i * m + i], 0.0));
        int k = i;
        while (k > 0 && out[k - 1] < v) { out[k] = out[k - 1]; k--; }
        out[k] = v;
    }
    return sweeps;
}

/* One-sided Jacobi: rotate the rows of B (m x n) until orthogonal; U (m x m) accumulates. */
static void row_jacobi_svd(double *B, int m, int n, double *U)
{
    for (int i = 0; i < m; i++)
        for (int j = 0; j < m; j++) U[i * m + j] = i == j ? 1.0 : 0.0;
    for (int it = 0; it < 60; it++) {
        int rotated = 0;
        for (int p = 0; p < m - 1; p++)
            for (int q = p + 1; q < m; q++) {
                double alpha = 0.0, beta = 0.0, gamma = 0.0;
                for (int k = 0; k < n; k++) {
                    alpha += B[p * n + k] * B[p * n + k];
                    beta += B[q * n + k] * B[q * n + k];
                    gamma += B[p * n + k] * B[q * n + k];
                }
                if (fabs(gamma) <= 1e-15 * sqrt(alpha * beta) || gamma == 0.0) continue;
                rotated = 1;
                double zeta = (beta - alpha) / (2.0 * gamma);
                double t = (zeta >= 0 ? 1.0 : -1.0) / (fabs(zeta) + sqrt(1.0 + zeta * zeta));
                double c = 1.0 / sqrt(1.0 + t * t), sn = c * t;
                for (int k = 0; k < n; k++) {
                    double bp = B[p * n + k], bq = B[q * n + k];
                    B[p * n + k] = c * bp - sn * bq; B[q * n + k] = sn * bp + c * bq;
                }
                for (int k = 0; k < m; k++) {
                    double up = U[k * m + p], uq = U[k * m + q];
                    U[k * m + p] = c * up - sn * uq; U[k * m + q] = sn * up + c * uq;
                }
            }
        if (!rotated) return;
    }
}

/* Js += d u_k v^T for a zero row k of B: v the first unit vector orthogonal to B's rows. */
static void add_free_direction(double *B, const double *U, int m, int n, int k, double d,
                               double *Js)
{
    double v[MAXN];
    for (int start = 0; start < n; start++) {
        for (int j = 0; j < n; j++) v[j] = j == start ? 1.0 : 0.0;
        for (int o = 0; o < m; o++) {
            double norm2 = 0.0, dot = 0.0;
            for (int j = 0; j < n; j++) norm2 += B[o * n + j] * B[o * n + j];
            if (o == k || norm2 == 0.0) continue;
            for (int j = 0; j < n; j++) dot += B[o * n + j] * v[j];
            dot /= norm2;
            for (int j = 0; j < n; j++) v[j] -= dot * B[o * n + j];
        }
        double norm = 0.0;
        for (int j = 0; j < n; j++) norm += v[j] * v[j];
        norm = sqrt(norm);
        if (norm > 0.5) {
            for (int j = 0; j < n; j++) {
                for (int i = 0; i < m; i++) Js[i * n + j] += d * U[i * m + k] * v[j] / norm;
                B[k * n + j] = v[j] / norm; /* so a later zero row takes another direction */
            }
            return;
        }
    }
}

/* JParse: raise singular values below gamma*sv[0]; scale e along those directions. */
static int jparse(const double *J, int m, int n, const double *e, double gamma, const double *sv,
                  double *Js, double *es, double *U, double *B)
{
    double floor_ = gamma * sv[0];
    memcpy(Js, J, sizeof(double) * m * n);
    memcpy(es, e, sizeof(double) * m);
    if (sv[m - 1] >= floor_) return 0;
    memcpy(B, J, sizeof(double) * m * n);
    row_jacobi_svd(B, m, n, U);
    for (int i = 0; i < m; i++) es[i] = 0.0;
    for (int k = 0; k < m; k++) {
        double s_k = 0.0;
        for (int j = 0; j < n; j++) s_k += B[k * n + j] * B[k * n + j];
        s_k = sqrt(s_k);
        double phi = floor_ > 0 ? dmin(1.0, s_k / floor_) : 1.0, c = 0.0;
        for (int i = 0; i < m; i++) c += U[i * m + k] * e[i];
        for (int i = 0; i < m; i++) es[i] += phi * c * U[i * m + k];
        double d = dmax(s_k, floor_) - s_k;
        if (d == 0.0) continue;
        if (s_k > 0.0) {
            for (int j = 0; j < n; j++) {
                double t = d * B[k * n + j] / s_k;
                for (int i = 0; i < m; i++) Js[i * n + j] += t * U[i * m + k];
            }
        } else {
            add_free_direction(B, U, m, n, k, d, Js);
        }
    }
    return 1;
}

/* N = I - Js^T (Js Js^T)^-1 Js (n x n); C (m x m), Y (m x n) scratch. 0 if rank-deficient. */
static int null_space_projector(const double *Js, int m, int n, double *N, double *C, double *Y)
{
    for (int i = 0; i < m; i++)
        for (int j = 0; j <= i; j++) {
            double t = 0.0;
            for (int k = 0; k < n; k++) t += Js[i * n + k] * Js[j * n + k];
            for (int k = 0; k < j; k++) t -= C[i * m + k] * C[j * m + k];
            if (i == j) {
                if (t <= 1e-14) { memset(N, 0, sizeof(double) * n * n); return 0; }
                C[i * m + i] = sqrt(t);
            } else {
                C[i * m + j] = t / C[j * m + j];
            }
        }
    for (int c = 0; c < n; c++)
        for (int i = 0; i < m; i++) {
            double t = Js[i * n + c];
            for (int k = 0; k < i; k++) t -= C[i * m + k] * Y[k * n + c];
            Y[i * n + c] = t / C[i * m + i];
        }
    for (int i = 0; i < n; i++)
        for (int j = 0; j <= i; j++) {
            double t = i == j ? 1.0 : 0.0;
            for (int k = 0; k < m; k++) t -= Y[k * n + i] * Y[k * n + j];
            N[i * n + j] = t; N[j * n + i] = t;
        }
    return 1;
}

/* The step's QP objective: H = Js^T Js + lambda I + mu N, g = -Js^T es - mu N d (lo is
 * scratch for d; step_bounds writes the bounds). */
static void qp_terms(const double *Js, int m, int n, const double *es, double damping,
                     double posture_weight, const double *posture, const double *mid,
                     const double *angles, double *H, double *g, double *lo, double *N,
                     double *C, double *Y)
{
    null_space_projector(Js, m, n, N, C, Y);
    for (int i = 0; i < n; i++) lo[i] = posture[i] * (mid[i] - angles[i]);
    for (int i = 0; i < n; i++) {
        for (int j = 0; j <= i; j++) {
            double t = 0.0;
            for (int k = 0; k < m; k++) t += Js[k * n + i] * Js[k * n + j];
            t += posture_weight * N[i * n + j];
            H[i * n + j] = t; H[j * n + i] = t;
        }
        H[i * n + i] += damping;
        double t = 0.0, nd = 0.0;
        for (int k = 0; k < m; k++) t += Js[k * n + i] * es[k];
        for (int j = 0; j < n; j++) nd += N[i * n + j] * lo[j];
        g[i] = -t - posture_weight * nd;
    }
}

/* Largest step [rad] toward a limit `room` [rad] away over dt [s] from which a joint of
 * acceleration limit a [rad/s^2] can still brake before it: v dt with v^2 = 2 a (room - v dt),
 * the viability bound sqrt(2 a margin) taken at the step's end. */
static double brakeable(double room, double a, double dt)
{
    double ad = a * dt;
    if (!(room < INFINITY)) return INFINITY; /* a continuous joint: no limit to brake for */
    room = dmax(room, 0.0);
    return dt * (2.0 * a * room / (ad + sqrt(ad * ad + 2.0 * a * room)));
}

/* The box of a step over dt [s]: position limits (a joint inside its margin band may not move
 * further toward its limit, but is not forced back), speed limits, and with finite
 * acceleration limits amax [rad/s^2] the change of velocity from vprev [rad/s] and the
 * viability bound near a position limit. Where the acceleration window misses the position and
 * speed box, the box wins: the limit is kept and the acceleration reported by the check. A NaN
 * vprev (the first step: the velocity before it is unknown) leaves the velocity change free. */
static void step_bounds(int n, const double *angles, const double *lo_limit,
                        const double *hi_limit, const double *vmax, const double *amax,
                        const double *vprev, double dt, double *lo, double *hi)
{
    for (int i = 0; i < n; i++) {
        double v = vmax[i] * dt;
        double l = dmax(-v, dmin(lo_limit[i] - angles[i], 0.0));
        double h = dmin(v, dmax(hi_limit[i] - angles[i], 0.0));
        double a = amax[i];
        if (isfinite(a) && a > 0.0 && dt > 0.0) {
            h = dmin(h, dmax(brakeable(hi_limit[i] - angles[i], a, dt), 0.0));
            l = dmax(l, -dmax(brakeable(angles[i] - lo_limit[i], a, dt), 0.0));
        }
        if (isfinite(a) && a > 0.0 && dt > 0.0 && !isnan(vprev[i])) {
            double al = dt * (vprev[i] - a * dt), ah = dt * (vprev[i] + a * dt);
            if (al > h) { l = h; }
            else if (ah < l) { h = l; }
            else { l = dmax(l, al); h = dmin(h, ah); }
        }
        lo[i] = l; hi[i] = h;
    }
}

/* Minimise over the free variables (at == 0) with the others fixed at x; Cholesky. */
static int solve_free(const double *H, int n, const double *g, const int64_t *at, double *x,
                      double *W, double *r, int64_t *free_)
{
    int k = 0;
    for (int i = 0; i < n; i++)
        if (at[i] == 0) free_[k++] = i;
    for (int a = 0; a < k; a++) {
        int64_t i = free_[a];
        double s = -g[i];
        for (int j = 0; j < n; j++)
            if (at[j] != 0) s -= H[i * n + j] * x[j];
        r[a] = s;
        for (int b = 0; b <= a; b++) {
            double t = H[i * n + free_[b]];
            for (int c = 0; c < b; c++) t -= W[a * n + c] * W[b * n + c];
            if (a == b) {
                if (t <= 0.0) return 0;
                W[a * n + a] = sqrt(t);
            } else {
                W[a * n + b] = t / W[b * n + b];
            }
        }
    }
    for (int a = 0; a < k; a++) {
        double s = r[a];
        for (int c = 0; c < a; c++) s -= W[a * n + c] * r[c];
        r[a] = s / W[a * n + a];
    }
    for (int a = k - 1; a >= 0; a--) {
        double s = r[a];
        for (int c = a + 1; c < k; c++) s -= W[c * n + a] * r[c];
        r[a] = s / W[a * n + a];
    }
    for (int a = 0; a < k; a++) x[free_[a]] = r[a];
    return 1;
}

/* Exact minimiser of 1/2 x^T H x + g^T x on lo <= x <= hi (primal active set). */
static int box_qp(const double *H, int n, const double *g, const double *lo, const double *hi,
                  double *x, int64_t *at, double *W, double *r, int64_t *free_, int max_iter)
{
    for (int i = 0; i < n; i++) at[i] = 0;
    for (int it = 0; it < max_iter; it++) {
        for (int i = 0; i < n; i++) {
            if (at[i] < 0) x[i] = lo[i];
            else if (at[i] > 0) x[i] = hi[i];
        }
        if (!solve_free(H, n, g, at, x, W, r, free_)) return NOT_POSITIVE_DEFINITE;
        double worst = 1e-12;
        int k = -1;
        for (int i = 0; i < n; i++)
            if (at[i] == 0) {
                double viol = dmax(lo[i] - x[i], x[i] - hi[i]);
                if (viol > worst) { worst = viol; k = i; }
            }
        if (k >= 0) { at[k] = x[k] < lo[k] ? -1 : 1; continue; }
        worst = 1e-12; k = -1;
        for (int i = 0; i < n; i++)
            if (at[i] != 0) {
                double grad = g[i];
                for (int j = 0; j < n; j++) grad += H[i * n + j] * x[j];
                double wrong = at[i] < 0 ? -grad : grad;
                if (wrong > worst) { worst = wrong; k = i; }
            }
        if (k < 0) break;
        at[k] = 0;
    }
    for (int i = 0; i < n; i++) x[i] = dmin(dmax(x[i], lo[i]), hi[i]);
    return SOLVED;
}

/* The minimiser with the bounds `at` active (the others free, solved for exactly), checked
 * against the KKT conditions of the whole box QP to relative tolerance ktol: SOLVED (out
 * holds it), NOT_POSITIVE_DEFINITE or NOT_OPTIMAL. */
static int polish_on(const double *H, int n, const double *g, const double *lo,
                     const double *hi, const double *x, const int64_t *at, double *out,
                     double *W, double *r, int64_t *free_, double ktol)
{
    for (int i = 0; i < n; i++) out[i] = at[i] < 0 ? lo[i] : at[i] > 0 ? hi[i] : x[i];
    if (!solve_free(H, n, g, at, out, W, r, free_)) return NOT_POSITIVE_DEFINITE;
    double gmax = 0.0, hmax = 0.0, xmax = 0.0;
    for (int i = 0; i < n; i++) {
        double row = 0.0;
        for (int j = 0; j < n; j++) row += fabs(H[i * n + j]);
        gmax = dmax(gmax, fabs(g[i])); hmax = dmax(hmax, row); xmax = dmax(xmax, fabs(out[i]));
    }
    double tol = ktol * (1.0 + gmax + hmax * xmax);
    for (int i = 0; i < n; i++) {
        double slack = ktol * (1.0 + dmax(fabs(lo[i]), fabs(hi[i])));
        if (out[i] < lo[i] - slack || out[i] > hi[i] + slack) return NOT_OPTIMAL;
        if (at[i] != 0) {
            double grad = g[i];
            for (int j = 0; j < n; j++) grad += H[i * n + j] * out[j];
            if ((at[i] < 0 && grad < -tol) || (at[i] > 0 && grad > tol)) return NOT_OPTIMAL;
        }
    }
    for (int i = 0; i < n; i++) out[i] = dmin(dmax(out[i], lo[i]), hi[i]);
    return SOLVED;
}

/* Polish an approximate box-QP minimiser x (ifrecon/ik/solvers/polish.py): H must be
 * positive definite; the bounds x lies within `band` of are tried as the active set, then
 * also those within room * (hi - lo) that its gradient pushes it toward. */
static int polish(const double *H, int n, const double *g, const double *lo, const double *hi,
                  const double *x, double *out, double band, double room, double ktol)
{
    double W[MAXN * MAXN], r[MAXN], grad[MAXN];
    int64_t at[MAXN] = {0}, free_[MAXN];
    for (int i = 0; i < n; i++) {
        if (!isfinite(x[i]) || lo[i] > hi[i]) return NOT_OPTIMAL;
        at[i] = 0;
        out[i] = 0.0;
    }
    if (!solve_free(H, n, g, at, out, W, r, free_)) return NOT_POSITIVE_DEFINITE;  /* all of H */
    for (int i = 0; i < n; i++) {
        grad[i] = g[i];
        for (int j = 0; j < n; j++) grad[i] += H[i * n + j] * x[j];
    }
    int status = NOT_OPTIMAL;
    for (int guess = 0; guess < 2 && status != SOLVED; guess++) {
        for (int i = 0; i < n; i++) {
            double near = guess ? room * (hi[i] - lo[i]) : -1.0;
            if (x[i] - lo[i] <= band || (x[i] - lo[i] <= near && grad[i] > 0)) at[i] = -1;
            else if (hi[i] - x[i] <= band || (hi[i] - x[i] <= near && grad[i] < 0)) at[i] = 1;
            else at[i] = 0;
        }
        status = polish_on(H, n, g, lo, hi, x, at, out, W, r, free_, ktol);
    }
    return status;
}

/* q of angles + fraction*dq; index = [nl, nc, lin_q..., lin_a..., cs_q..., cs_a...]. */
static void configuration(const double *angles, const double *dq, double fraction, double *q,
                          const int64_t *index)
{
    int64_t nl = index[0], nc = index[1];
    const int64_t *lin_q = index + 2, *lin_a = lin_q + nl, *cs_q = lin_a + nl, *cs_a = cs_q + nc;
    for (int64_t k = 0; k < nl; k++) q[lin_q[k]] = angles[lin_a[k]] + fraction * dq[lin_a[k]];
    for (int64_t k = 0; k < nc; k++) {
        double a = angles[cs_a[k]] + fraction * dq[cs_a[k]];
        q[cs_q[k]] = cos(a); q[cs_q[k] + 1] = sin(a);
    }
}

/* Scaled J, its singular values, the error to the target; out = [pos err, rot err, ratio, prod]. */
static void measure(const double *J_raw, int n, const double *p, const double *R,
                    const double *tp, const double *tR, double inv_length, double *J, double *sv,
                    double *e, double *out, double *work, double *V, double *M, double *B)
{
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < n; j++) {
            J[i * n + j] = J_raw[i * n + j] * inv_length;
            J[(i + 3) * n + j] = J_raw[(i + 3) * n + j];
        }
    singular_values(J, 6, n, sv, V, M, B);
    pose_error(p, R, tp, tR, inv_length, e, work);
    out[0] = sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]) / inv_length;
    out[1] = sqrt(e[3] * e[3] + e[4] * e[4] + e[5] * e[5]);
    out[2] = sv[0] > 0 ? sv[5] / sv[0] : 0.0;
    double prod = 1.0;
    for (int i = 0; i < 6; i++) prod *= sv[i];
    out[3] = prod;
}

/* Body twist xi = log(T^-1 T_target) = [v; w] in the frame's axes (Pinocchio's log6). */
static void log6_body(const double *p, const double *R, const double *tp, const double *tR,
                      double *xi, double *work)
{
    double d0 = tp[0] - p[0], d1 = tp[1] - p[1], d2 = tp[2] - p[2];
    for (int i = 0; i < 3; i++) {
        xi[i] = R[i] * d0 + R[3 + i] * d1 + R[6 + i] * d2;
        for (int j = 0; j < 3; j++)
            work[i * 3 + j] = R[i] * tR[j] + R[3 + i] * tR[3 + j] + R[6 + i] * tR[6 + j];
    }
    rotation_log(work, xi + 3);
    double w0 = xi[3], w1 = xi[4], w2 = xi[5], t2 = w0 * w0 + w1 * w1 + w2 * w2, c;
    if (t2 < 1e-6) {
        c = 1.0 / 12.0 + t2 / 720.0 + t2 * t2 / 30240.0;
    } else {
        double t = sqrt(t2);
        c = (1.0 - t * sin(t) / (2.0 * (1.0 - cos(t)))) / t2;
    }
    double u0 = xi[0], u1 = xi[1], u2 = xi[2];
    double cx0 = w1 * u2 - w2 * u1, cx1 = w2 * u0 - w0 * u2, cx2 = w0 * u1 - w1 * u0;
    double cc0 = w1 * cx2 - w2 * cx1, cc1 = w2 * cx0 - w0 * cx2, cc2 = w0 * cx1 - w1 * cx0;
    xi[0] = u0 - 0.5 * cx0 + c * cc0;
    xi[1] = u1 - 0.5 * cx1 + c * cc1;
    xi[2] = u2 - 0.5 * cx2 + c * cc2;
}

/* P = I - ad/2 + ad^2/12 - ad^4/720 by 3x3 blocks (Pinocchio's Jlog6 of the inverse). */
static void log_jacobian(const double *xi, double *P, double *A, double *A2)
{
    double v0 = xi[0], v1 = xi[1], v2 = xi[2], w0 = xi[3], w1 = xi[4], w2 = xi[5];
    memset(A, 0, sizeof(double) * 36);
    A[0 * 6 + 1] = -w2; A[0 * 6 + 2] = w1; A[1 * 6 + 2] = -w0;
    A[1 * 6 + 0] = w2; A[2 * 6 + 0] = -w1; A[2 * 6 + 1] = w0;
    A[0 * 6 + 4] = -v2; A[0 * 6 + 5] = v1; A[1 * 6 + 5] = -v0;
    A[1 * 6 + 3] = v2; A[2 * 6 + 3] = -v1; A[2 * 6 + 4] = v0;
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) {
            double w2ij = 0.0, x = 0.0;
            for (int k = 0; k < 3; k++) {
                w2ij += A[i * 6 + k] * A[k * 6 + j];
                x += A[i * 6 + k] * A[k * 6 + j + 3] + A[i * 6 + k + 3] * A[k * 6 + j];
            }
            A2[i * 6 + j] = w2ij; A2[i * 6 + j + 3] = x;
        }
    memset(P, 0, sizeof(double) * 36);
    for (int i = 0; i < 3; i++) {
        for (int j = 0; j < 3; j++) {
            double w4 = 0.0, y = 0.0;
            for (int k = 0; k < 3; k++) {
                w4 += A2[i * 6 + k] * A2[k * 6 + j];
                y += A2[i * 6 + k] * A2[k * 6 + j + 3] + A2[i * 6 + k + 3] * A2[k * 6 + j];
            }
            double d = -w4 / 720.0 + A2[i * 6 + j] / 12.0 - 0.5 * A[i * 6 + j];
            P[i * 6 + j] = d; P[(i + 3) * 6 + j + 3] = d;
            P[i * 6 + j + 3] = -y / 720.0 + A2[i * 6 + j + 3] / 12.0 - 0.5 * A[i * 6 + j + 3];
        }
        P[i * 6 + i] += 1.0; P[(i + 3) * 6 + i + 3] += 1.0;
    }
}

/* ------------------------------------------------------------------ the workspace */
enum { JAC, SV, POS, ROT, ERR, JT, JS, ES, H, G, LO, HI, DQ, PREVIOUS, P, A, A2, NULLP, Y,
       WORK3, WORK6, OUT, QP_WORK, QP_RHS, ANGLES, MID, POSTURE, LO_LIMIT, HI_LIMIT, VMAX,
       EIGVECS, WORK6B, AMAX, VPREV, N_ARRAYS };
enum { INV_LENGTH, GAMMA, DAMPING, POSTURE_WEIGHT, DT_NOW };

typedef struct { double *w; double *a[N_ARRAYS]; int n; } WS;

static void ws_init(WS *ws, double *w, const int64_t *layout, int n)
{
    ws->w = w; ws->n = n;
    for (int k = 0; k < N_ARRAYS; k++) ws->a[k] = w + layout[k];
}

static int prepare(WS *ws, const double *J_body, const double *tp, const double *tR, double dt)
{
    double **v = ws->a, *w = ws->w, inv_length = w[INV_LENGTH];
    int n = ws->n;
    double *e = v[ERR], *Pm = v[P], *Jt = v[JT];
    log6_body(v[POS], v[ROT], tp, tR, e, v[WORK3]);
    log_jacobian(e, Pm, v[A], v[A2]);
    for (int i = 0; i < 3; i++) e[i] *= inv_length;
    for (int i = 0; i < 6; i++) {
        double scale = i < 3 ? inv_length : 1.0;
        int first = i < 3 ? 0 : 3; /* P's lower-left block is 0 */
        for (int k = 0; k < n; k++) {
            double t = 0.0;
            for (int j = first; j < 6; j++) t += Pm[i * 6 + j] * J_body[j * n + k];
            Jt[i * n + k] = scale * t;
        }
    }
    int singular = jparse(Jt, 6, n, e, w[GAMMA], v[SV], v[JS], v[ES], v[A], v[Y]);
    qp_terms(v[JS], 6, n, v[ES], w[DAMPING], w[POSTURE_WEIGHT], v[POSTURE], v[MID], v[ANGLES],
             v[H], v[G], v[LO], v[NULLP], v[A], v[Y]);
    step_bounds(n, v[ANGLES], v[LO_LIMIT], v[HI_LIMIT], v[VMAX], v[AMAX], v[VPREV], dt, v[LO],
                v[HI]);
    w[DT_NOW] = dt;
    return singular;
}

static int solve_exact(WS *ws, int64_t *iw)
{
    double **v = ws->a;
    int n = ws->n;
    return box_qp(v[H], n, v[G], v[LO], v[HI], v[DQ], iw, v[QP_WORK], v[QP_RHS], iw + n, 50)
           == SOLVED;
}

/* Clip dq into its bounds, add it to the angles, write q and the next midpoint q_mid. */
static void take_step(WS *ws, const int64_t *index, double *q, double *q_mid)
{
    double **v = ws->a, *dq = v[DQ], *angles = v[ANGLES];
    for (int i = 0; i < ws->n; i++) {
        dq[i] = dmin(dmax(dq[i], v[LO][i]), v[HI][i]);
        angles[i] += dq[i];
        v[PREVIOUS][i] = dq[i];
        v[VPREV][i] = ws->w[DT_NOW] > 0.0 ? dq[i] / ws->w[DT_NOW] : 0.0;
    }
    configuration(angles, dq, 0.0, q, index);
    configuration(angles, dq, 0.5, q_mid, index);
}

static int integrate_exact(WS *ws, int64_t *iw, const int64_t *index, double *q, double *q_mid)
{
    int ok = solve_exact(ws, iw);
    if (!ok) memset(ws->a[DQ], 0, sizeof(double) * ws->n);
    take_step(ws, index, q, q_mid);
    return ok;
}

/* Take a solver's answer x as the step if it lies within the bounds (to 1e-9 rad), else
 * solve exactly: 0 when x was taken, 1 when the exact solution replaced it, 2 when that
 * failed too (the step is then 0). */
static int integrate_answer(WS *ws, const double *x, int64_t *iw, const int64_t *index,
                            double *q, double *q_mid)
{
    int n = ws->n, inside = 1, status = 0;
    double *lo = ws->a[LO], *hi = ws->a[HI], *dq = ws->a[DQ];
    for (int i = 0; i < n; i++)
        if (!(x[i] >= lo[i] - 1e-9 && x[i] <= hi[i] + 1e-9)) inside = 0; /* NaN: not inside */
    if (inside) memcpy(dq, x, sizeof(double) * n);
    else if (solve_exact(ws, iw)) status = 1;
    else { memset(dq, 0, sizeof(double) * n); status = 2; }
    take_step(ws, index, q, q_mid);
    return status;
}

/* Polish an iterative solver's answer x on the buffer's QP (see polish()) and take it as
 * integrate_answer does (0, 1 or 2); when the polish refuses it, solve exactly: 3, or 2 when
 * that fails too. */
static int integrate_polished(WS *ws, const double *x, double band, double room, double ktol,
                              int64_t *iw, const int64_t *index, double *q, double *q_mid)
{
    double **v = ws->a, out[MAXN];
    if (polish(v[H], ws->n, v[G], v[LO], v[HI], x, out, band, room, ktol) == SOLVED)
        return integrate_answer(ws, out, iw, index, q, q_mid);
    return integrate_exact(ws, iw, index, q, q_mid) ? 3 : 2;
}

static void measure_ws(WS *ws, const double *J_raw, const double *p, const double *R,
                       const double *tp, const double *tR)
{
    double **v = ws->a;
    memcpy(v[POS], p, sizeof(double) * 3);
    memcpy(v[ROT], R, sizeof(double) * 9);
    measure(J_raw, ws->n, v[POS], v[ROT], tp, tR, ws->w[INV_LENGTH], v[JAC], v[SV], v[ERR],
            v[OUT], v[WORK3], v[EIGVECS], v[WORK6], v[WORK6B]);
}

/* ------------------------------------------------------------------ the chain */
enum { REVOLUTE, REVOLUTE_X, REVOLUTE_Y, REVOLUTE_Z, PRISMATIC };

typedef struct {
    int nj, frame_joint;
    const int64_t *parent, *kind, *idx_q, *cos_sin, *idx_v, *support;
    const double *rotation, *translation, *axis, *frame_rotation, *frame_translation;
    double *world_rotation, *world_translation;
} Chain;

/* The frame's placement (p, R) and Jacobian J (6 x nv): LOCAL if local, else
 * LOCAL_WORLD_ALIGNED, as pin.computeFrameJacobian. */
static void frame_kinematics(const Chain *c, const double *q, int local, double *p, double *R,
                             double *J, int nv)
{
    double work[9];
    for (int j = 1; j < c->nj; j++) {
        const double *Rp = c->world_rotation + 9 * c->parent[j];
        const double *tp = c->world_translation + 3 * c->parent[j];
        const double *Mr = c->rotation + 9 * j, *Mt = c->translation + 3 * j;
        const double *ax = c->axis + 3 * j;
        double *Rj = c->world_rotation + 9 * j, *tj = c->world_translation + 3 * j;
        for (int r = 0; r < 3; r++) {
            tj[r] = tp[r] + Rp[r * 3] * Mt[0] + Rp[r * 3 + 1] * Mt[1] + Rp[r * 3 + 2] * Mt[2];
            for (int k = 0; k < 3; k++)
                work[r * 3 + k] = Rp[r * 3] * Mr[k] + Rp[r * 3 + 1] * Mr[3 + k]
                                  + Rp[r * 3 + 2] * Mr[6 + k];
        }
        int64_t k = c->idx_q[j];
        if (c->kind[j] == PRISMATIC) {
            double d = q[k];
            for (int r = 0; r < 3; r++) {
                tj[r] += d * (work[r * 3] * ax[0] + work[r * 3 + 1] * ax[1]
                              + work[r * 3 + 2] * ax[2]);
                for (int m = 0; m < 3; m++) Rj[r * 3 + m] = work[r * 3 + m];
            }
            continue;
        }
        double co, si;
        if (c->cos_sin[j]) { co = q[k]; si = q[k + 1]; } else { co = cos(q[k]); si = sin(q[k]); }
        if (c->kind[j] == REVOLUTE_Z) {
            for (int r = 0; r < 3; r++) {
                double w0 = work[r * 3], w1 = work[r * 3 + 1];
                Rj[r * 3] = w0 * co + w1 * si; Rj[r * 3 + 1] = w1 * co - w0 * si;
                Rj[r * 3 + 2] = work[r * 3 + 2];
            }
        } else if (c->kind[j] == REVOLUTE_Y) {
            for (int r = 0; r < 3; r++) {
                double w0 = work[r * 3], w2 = work[r * 3 + 2];
                Rj[r * 3] = w0 * co - w2 * si; Rj[r * 3 + 1] = work[r * 3 + 1];
                Rj[r * 3 + 2] = w2 * co + w0 * si;
            }
        } else if (c->kind[j] == REVOLUTE_X) {
            for (int r = 0; r < 3; r++) {
                double w1 = work[r * 3 + 1], w2 = work[r * 3 + 2];
                Rj[r * 3] = work[r * 3]; Rj[r * 3 + 1] = w1 * co + w2 * si;
                Rj[r * 3 + 2] = w2 * co - w1 * si;
            }
        } else { /* Rodrigues about any unit axis */
            double x = ax[0], y = ax[1], z = ax[2], m = 1.0 - co, E[9];
            E[0] = co + m * x * x; E[1] = m * x * y - si * z; E[2] = m * x * z + si * y;
            E[3] = m * x * y + si * z; E[4] = co + m * y * y; E[5] = m * y * z - si * x;
            E[6] = m * x * z - si * y; E[7] = m * y * z + si * x; E[8] = co + m * z * z;
            matmul(work, 3, 3, E, 3, Rj);
        }
    }
    const double *Rf = c->world_rotation + 9 * c->frame_joint;
    const double *tf = c->world_translation + 3 * c->frame_joint;
    const double *fr = c->frame_rotation, *ft = c->frame_translation;
    for (int r = 0; r < 3; r++) {
        p[r] = tf[r] + Rf[r * 3] * ft[0] + Rf[r * 3 + 1] * ft[1] + Rf[r * 3 + 2] * ft[2];
        for (int k = 0; k < 3; k++)
            R[r * 3 + k] = Rf[r * 3] * fr[k] + Rf[r * 3 + 1] * fr[3 + k] + Rf[r * 3 + 2] * fr[6 + k];
    }
    memset(J, 0, sizeof(double) * 6 * nv);
    for (int j = 1; j < c->nj; j++) {
        if (!c->support[j]) continue;
        const double *Rj = c->world_rotation + 9 * j, *tj = c->world_translation + 3 * j;
        const double *ax = c->axis + 3 * j;
        double w0 = Rj[0] * ax[0] + Rj[1] * ax[1] + Rj[2] * ax[2];
        double w1 = Rj[3] * ax[0] + Rj[4] * ax[1] + Rj[5] * ax[2];
        double w2 = Rj[6] * ax[0] + Rj[7] * ax[1] + Rj[8] * ax[2];
        double v0, v1, v2;
        if (c->kind[j] == PRISMATIC) {
            v0 = w0; v1 = w1; v2 = w2; w0 = w1 = w2 = 0.0;
        } else { /* w x (p - p_j) */
            double d0 = p[0] - tj[0], d1 = p[1] - tj[1], d2 = p[2] - tj[2];
            v0 = w1 * d2 - w2 * d1; v1 = w2 * d0 - w0 * d2; v2 = w0 * d1 - w1 * d0;
        }
        int64_t col = c->idx_v[j];
        if (local) {
            J[0 * nv + col] = R[0] * v0 + R[3] * v1 + R[6] * v2;
            J[1 * nv + col] = R[1] * v0 + R[4] * v1 + R[7] * v2;
            J[2 * nv + col] = R[2] * v0 + R[5] * v1 + R[8] * v2;
            J[3 * nv + col] = R[0] * w0 + R[3] * w1 + R[6] * w2;
            J[4 * nv + col] = R[1] * w0 + R[4] * w1 + R[7] * w2;
            J[5 * nv + col] = R[2] * w0 + R[5] * w1 + R[8] * w2;
        } else {
            J[0 * nv + col] = v0; J[1 * nv + col] = v1; J[2 * nv + col] = v2;
            J[3 * nv + col] = w0; J[4 * nv + col] = w1; J[5 * nv + col] = w2;
        }
    }
}

/* World target (tp, tR) of a base-frame pose; quaternion (x, y, z, w) as Eigen's. */
static void target(const double *pos, const double *quat, const double *bR, const double *bt,
                   double *tp, double *tR)
{
    double x = quat[0], y = quat[1], z = quat[2], w = quat[3], M[9];
    double tx = 2.0 * x, ty = 2.0 * y, tz = 2.0 * z;
    double twx = tx * w, twy = ty * w, twz = tz * w, txx = tx * x, txy = ty * x, txz = tz * x;
    double tyy = ty * y, tyz = tz * y, tzz = tz * z;
    M[0] = 1.0 - (tyy + tzz); M[1] = txy - twz; M[2] = txz + twy;
    M[3] = txy + twz; M[4] = 1.0 - (txx + tzz); M[5] = tyz - twx;
    M[6] = txz - twy; M[7] = tyz + twx; M[8] = 1.0 - (txx + tyy);
    for (int r = 0; r < 3; r++) {
        tp[r] = bt[r] + bR[r * 3] * pos[0] + bR[r * 3 + 1] * pos[1] + bR[r * 3 + 2] * pos[2];
        for (int k = 0; k < 3; k++)
            tR[r * 3 + k] = bR[r * 3] * M[k] + bR[r * 3 + 1] * M[3 + k] + bR[r * 3 + 2] * M[6 + k];
    }
}

/* ------------------------------------------------------------------ argument handling */
typedef struct { Py_buffer b[48]; int n; } Bufs;

static void release(Bufs *B)
{
    for (int i = 0; i < B->n; i++) PyBuffer_Release(&B->b[i]);
    B->n = 0;
}

/* A C-contiguous array of at least `need` items of type `code` ('d' float64, 'q' int64,
 * 'B' uint8), writable if asked; NULL with an exception otherwise. */
static void *arr(Bufs *B, PyObject *o, char code, Py_ssize_t need, int writable, const char *what)
{
    Py_buffer *b = &B->b[B->n];
    int flags = PyBUF_C_CONTIGUOUS | PyBUF_FORMAT | (writable ? PyBUF_WRITABLE : 0);
    if (PyObject_GetBuffer(o, b, flags) < 0) {
        PyErr_Format(PyExc_TypeError, "%s: expected a C-contiguous%s array", what,
                     writable ? " writable" : "");
        return NULL;
    }
    B->n++;
    const char *f = b->format ? b->format : "B";
    if (*f == '<' || *f == '=' || *f == '@') f++;
    int ok = b->itemsize == (code == 'B' ? 1 : 8)
             && (*f == code || (code == 'q' && *f == 'l' && sizeof(long) == 8));
    if (!ok) {
        PyErr_Format(PyExc_TypeError, "%s: expected items of type '%c', got '%s'", what, code,
                     b->format ? b->format : "B");
        return NULL;
    }
    if (b->len / b->itemsize < need) {
        PyErr_Format(PyExc_ValueError, "%s: expected at least %zd items, got %zd", what, need,
                     b->len / b->itemsize);
        return NULL;
    }
    return b->buf;
}

/* items in the buffer `arr` took last */
static Py_ssize_t last_count(const Bufs *B)
{
    const Py_buffer *b = &B->b[B->n - 1];
    return b->len / b->itemsize;
}

/* index = [nl, nc, lin_q (nl), lin_a (nl), cs_q (nc), cs_a (nc)]: every entry in range for
 * n joint angles and a configuration of nq numbers (a wrong one would reach past q). */
static int check_index(const int64_t *index, Py_ssize_t len, int n, Py_ssize_t nq)
{
    int64_t nl = index[0], nc = index[1];
    if (nl < 0 || nc < 0 || nl + nc != n || len < 2 + 2 * (nl + nc)) {
        PyErr_SetString(PyExc_ValueError, "index: expected [nl, nc, lin_q, lin_a, cs_q, cs_a] "
                        "for n joints");
        return 0;
    }
    const int64_t *lin_q = index + 2, *lin_a = lin_q + nl, *cs_q = lin_a + nl, *cs_a = cs_q + nc;
    for (int64_t k = 0; k < nl; k++)
        if (lin_q[k] < 0 || lin_q[k] >= nq || lin_a[k] < 0 || lin_a[k] >= n) goto bad;
    for (int64_t k = 0; k < nc; k++)
        if (cs_q[k] < 0 || cs_q[k] >= nq - 1 || cs_a[k] < 0 || cs_a[k] >= n) goto bad;
    return 1;
bad:
    PyErr_SetString(PyExc_ValueError, "index: an entry out of range of q or of the joints");
    return 0;
}

/* the chain's indices in range of q (nq numbers) and of the Jacobian's nv columns */
static int check_chain(const Chain *c, Py_ssize_t nq, int nv)
{
    for (int j = 1; j < c->nj; j++) {
        if (c->idx_q[j] < 0 || c->idx_q[j] >= nq - (c->cos_sin[j] ? 1 : 0)
            || c->idx_v[j] < 0 || c->idx_v[j] >= nv
            || c->kind[j] < REVOLUTE || c->kind[j] > PRISMATIC) {
            PyErr_SetString(PyExc_ValueError, "chain: a joint's index or kind is out of range "
                            "of q or of the Jacobian");
            return 0;
        }
    }
    return 1;
}

/* Copy a float64 matrix of `rows` x `cols` in any strides (e.g. Pinocchio's column-major
 * views) from buffer `b` into `out` in C order; -1 with an exception if it is not one. */
static int copy_matrix(const Py_buffer *b, int rows, int cols, double *out, const char *what)
{
    const char *f = b->format ? b->format : "B";
    if (*f == '<' || *f == '=' || *f == '@') f++;
    Py_ssize_t total = (Py_ssize_t)rows * cols;
    int shape_ok = (b->ndim == 2 && b->shape[0] == rows && b->shape[1] == cols)
                   || (b->ndim == 1 && b->shape[0] == total && rows * cols == total);
    if (b->itemsize != 8 || *f != 'd' || !shape_ok) {
        PyErr_Format(PyExc_ValueError, "%s: expected a %d x %d float64 array", what, rows, cols);
        return -1;
    }
    for (int i = 0; i < rows; i++)
        for (int j = 0; j < cols; j++) {
            Py_ssize_t off = b->ndim == 2 ? i * b->strides[0] + j * b->strides[1]
                                          : (i * cols + j) * b->strides[0];
            out[i * cols + j] = *(const double *)((const char *)b->buf + off);
        }
    return 0;
}

/* A float64 matrix of `rows` x `cols` in any strides, copied into `out` in C order. */
static int read_matrix(PyObject *o, int rows, int cols, double *out, const char *what)
{
    Py_buffer b;
    if (PyObject_GetBuffer(o, &b, PyBUF_RECORDS_RO) < 0) {
        PyErr_Format(PyExc_TypeError, "%s: expected a float64 array", what);
        return -1;
    }
    int status = copy_matrix(&b, rows, cols, out, what);
    PyBuffer_Release(&b);
    return status;
}

#define NEED(x) do { if (!(x)) { release(&B); return NULL; } } while (0)

static int check_n(int n)
{
    if (n < 1 || n > MAXN) {
        PyErr_Format(PyExc_ValueError, "n: expected 1 to %d joints, got %d", MAXN, n);
        return 0;
    }
    return 1;
}

/* the chain's 14 items, as ifrecon.ik.chain.SerialChain lays them out */
static int get_chain(Bufs *B, PyObject *t, Chain *c)
{
    if (!PyTuple_Check(t) || PyTuple_GET_SIZE(t) != 14) {
        PyErr_SetString(PyExc_TypeError, "chain: expected the 14-tuple of a SerialChain");
        return 0;
    }
    PyObject *parent = PyTuple_GET_ITEM(t, 0);
    Py_buffer probe;
    if (PyObject_GetBuffer(parent, &probe, PyBUF_SIMPLE) < 0) return 0;
    int nj = (int)(probe.len / 8);
    PyBuffer_Release(&probe);
    c->nj = nj;
    if (!(c->parent = arr(B, parent, 'q', nj, 0, "chain.parent"))) return 0;
    if (!(c->rotation = arr(B, PyTuple_GET_ITEM(t, 1), 'd', 9 * nj, 0, "chain.rotation")))
        return 0;
    if (!(c->translation = arr(B, PyTuple_GET_ITEM(t, 2), 'd', 3 * nj, 0, "chain.translation")))
        return 0;
    if (!(c->axis = arr(B, PyTuple_GET_ITEM(t, 3), 'd', 3 * nj, 0, "chain.axis"))) return 0;
    if (!(c->kind = arr(B, PyTuple_GET_ITEM(t, 4), 'q', nj, 0, "chain.kind"))) return 0;
    if (!(c->idx_q = arr(B, PyTuple_GET_ITEM(t, 5), 'q', nj, 0, "chain.idx_q"))) return 0;
    if (!(c->cos_sin = arr(B, PyTuple_GET_ITEM(t, 6), 'q', nj, 0, "chain.cos_sin"))) return 0;
    if (!(c->idx_v = arr(B, PyTuple_GET_ITEM(t, 7), 'q', nj, 0, "chain.idx_v"))) return 0;
    if (!(c->support = arr(B, PyTuple_GET_ITEM(t, 8), 'q', nj, 0, "chain.support"))) return 0;
    long long frame_joint = PyLong_AsLongLong(PyTuple_GET_ITEM(t, 9));
    if (PyErr_Occurred()) return 0;
    c->frame_joint = (frame_joint >= 0 && frame_joint < nj) ? (int)frame_joint : -1;
    if (c->frame_joint < 0) {
        PyErr_SetString(PyExc_ValueError, "chain.frame_joint: out of range");
        return 0;
    }
    if (!(c->frame_rotation = arr(B, PyTuple_GET_ITEM(t, 10), 'd', 9, 0, "chain.frame_rotation")))
        return 0;
    if (!(c->frame_translation = arr(B, PyTuple_GET_ITEM(t, 11), 'd', 3, 0,
                                     "chain.frame_translation")))
        return 0;
    if (!(c->world_rotation = arr(B, PyTuple_GET_ITEM(t, 12), 'd', 9 * nj, 1,
                                  "chain.world_rotation")))
        return 0;
    if (!(c->world_translation = arr(B, PyTuple_GET_ITEM(t, 13), 'd', 3 * nj, 1,
                                     "chain.world_translation")))
        return 0;
    for (int j = 1; j < nj; j++)
        if (c->parent[j] < 0 || c->parent[j] >= j) {
            PyErr_SetString(PyExc_ValueError, "chain.parent: every parent must come first");
            return 0;
        }
    return 1;
}

/* the workspace: w, layout (N_ARRAYS offsets), checked against the size of w */
static int get_ws(Bufs *B, PyObject *w_obj, PyObject *layout_obj, int n, WS *ws)
{
    if (!check_n(n)) return 0;
    const int64_t *layout = arr(B, layout_obj, 'q', N_ARRAYS + 1, 0, "layout");
    if (!layout) return 0;
    double *w = arr(B, w_obj, 'd', 0, 1, "w");
    if (!w) return 0;
    Py_ssize_t len = last_count(B);
    if (layout[N_ARRAYS] > len) {
        PyErr_Format(PyExc_ValueError, "w: expected at least %lld items, got %zd",
                     (long long)layout[N_ARRAYS], len);
        return 0;
    }
    for (int k = 0; k <= N_ARRAYS; k++)  /* in range and in order: differences cannot wrap */
        if (layout[k] < 5 || layout[k] > len || (k > 0 && layout[k] < layout[k - 1])) goto bad;
    /* what the phases use of each array: a layout that gives one less would let them
     * write past it (workspace.sizes gives exactly these) */
    Py_ssize_t nn = (Py_ssize_t)n * n, need[N_ARRAYS] = {
        6 * n, 6, 3, 9, 6, 6 * n, 6 * n, 6, nn, n, n, n, n, n, 36, 36, 36, nn, 6 * n, 9, 36, 4,
        nn, n, n, n, n, n, n, n, 36, 36, n, n};
    for (int k = 0; k < N_ARRAYS; k++)
        if (layout[k + 1] - layout[k] < need[k]) goto bad;
    ws_init(ws, w, layout, n);
    return 1;
bad:
    PyErr_SetString(PyExc_ValueError, "layout: an array's offsets out of range for n joints");
    return 0;
}

/* the integration's arguments: iw (2n int64 scratch), index, q and q_mid (nq, written);
 * *nq_out receives len(q) */
static int get_step(Bufs *B, PyObject *iwo, PyObject *indexo, PyObject *qo, PyObject *qmo,
                    int n, int64_t **iw, int64_t **index, double **q, double **qm,
                    Py_ssize_t *nq_out)
{
    if (!(*iw = arr(B, iwo, 'q', 2 * n, 1, "iw"))) return 0;
    if (!(*index = arr(B, indexo, 'q', 2, 0, "index"))) return 0;
    Py_ssize_t index_len = last_count(B);
    if (!(*q = arr(B, qo, 'd', 1, 1, "q"))) return 0;
    Py_ssize_t nq = last_count(B);
    if (!(*qm = arr(B, qmo, 'd', nq, 1, "q_mid"))) return 0;
    *nq_out = nq;
    return check_index(*index, index_len, n, nq);
}

/* ------------------------------------------------------------------ Python functions */
static PyObject *py_prepare_step(PyObject *self, PyObject *args)
{
    PyObject *w, *layout, *Jo, *tpo, *tRo;
    int n;
    double dt, tp[3], tR[9];
    if (!PyArg_ParseTuple(args, "OOiOOOd", &w, &layout, &n, &Jo, &tpo, &tRo, &dt)) return NULL;
    Bufs B = {.n = 0};
    WS ws;
    NEED(get_ws(&B, w, layout, n, &ws));
    double Jb[6 * MAXN];
    NEED(read_matrix(Jo, 6, n, Jb, "J_body") == 0);
    NEED(read_matrix(tpo, 3, 1, tp, "tp") == 0);
    NEED(read_matrix(tRo, 3, 3, tR, "tR") == 0);
    int singular = prepare(&ws, Jb, tp, tR, dt);
    release(&B);
    return PyBool_FromLong(singular);
}

static PyObject *py_integrate_exact(PyObject *self, PyObject *args)
{
    settle_vector_state();
    PyObject *w, *layout, *iwo, *indexo, *qo, *qmo;
    int n;
    if (!PyArg_ParseTuple(args, "OOiOOOO", &w, &layout, &n, &iwo, &indexo, &qo, &qmo))
        return NULL;
    Bufs B = {.n = 0};
    WS ws;
    NEED(get_ws(&B, w, layout, n, &ws));
    int64_t *iw, *index;
    double *q, *qm;
    Py_ssize_t nq;
    NEED(get_step(&B, iwo, indexo, qo, qmo, n, &iw, &index, &q, &qm, &nq));
    int ok = integrate_exact(&ws, iw, index, q, qm);
    release(&B);
    return PyBool_FromLong(ok);
}

static PyObject *py_integrate_answer(PyObject *self, PyObject *args)
{
    settle_vector_state();
    PyObject *w, *layout, *xo, *iwo, *indexo, *qo, *qmo;
    int n;
    if (!PyArg_ParseTuple(args, "OOiOOOOO", &w, &layout, &n, &xo, &iwo, &indexo, &qo, &qmo))
        return NULL;
    Bufs B = {.n = 0};
    WS ws;
    NEED(get_ws(&B, w, layout, n, &ws));
    double x[MAXN];
    NEED(read_matrix(xo, n, 1, x, "x") == 0);
    int64_t *iw, *index;
    double *q, *qm;
    Py_ssize_t nq;
    NEED(get_step(&B, iwo, indexo, qo, qmo, n, &iw, &index, &q, &qm, &nq));
    int status = integrate_answer(&ws, x, iw, index, q, qm);
    release(&B);
    return PyLong_FromLong(status);
}

static PyObject *py_measure_step(PyObject *self, PyObject *args)
{
    PyObject *w, *layout, *Jo, *po, *Ro, *tpo, *tRo;
    int n;
    if (!PyArg_ParseTuple(args, "OOiOOOOO", &w, &layout, &n, &Jo, &po, &Ro, &tpo, &tRo))
        return NULL;
    Bufs B = {.n = 0};
    WS ws;
    NEED(get_ws(&B, w, layout, n, &ws));
    double J[6 * MAXN], p[3], R[9], tp[3], tR[9];
    NEED(read_matrix(Jo, 6, n, J, "J_raw") == 0);
    NEED(read_matrix(po, 3, 1, p, "p") == 0);
    NEED(read_matrix(Ro, 3, 3, R, "R") == 0);
    NEED(read_matrix(tpo, 3, 1, tp, "tp") == 0);
    NEED(read_matrix(tRo, 3, 3, tR, "tR") == 0);
    measure_ws(&ws, J, p, R, tp, tR);
    release(&B);
    Py_RETURN_NONE;
}

static PyObject *py_frame_kinematics(PyObject *self, PyObject *args)
{
    PyObject *chain, *qo, *po, *Ro, *Jo;
    int local, nv;
    if (!PyArg_ParseTuple(args, "OOpiOOO", &chain, &qo, &local, &nv, &po, &Ro, &Jo)) return NULL;
    Bufs B = {.n = 0};
    Chain c;
    NEED(check_n(nv));
    NEED(get_chain(&B, chain, &c));
    double *q, *p, *R, *J;
    NEED(q = arr(&B, qo, 'd', 1, 0, "q"));
    NEED(check_chain(&c, last_count(&B), nv));
    NEED(p = arr(&B, po, 'd', 3, 1, "p"));
    NEED(R = arr(&B, Ro, 'd', 9, 1, "R"));
    NEED(J = arr(&B, Jo, 'd', 6 * nv, 1, "J"));
    frame_kinematics(&c, q, local, p, R, J, nv);
    release(&B);
    Py_RETURN_NONE;
}

/* track(w, layout, n, iw, index, q, q_mid, chain, base_R, base_t, position, orientation,
 *       time, stop, stop_position, stop_orientation, stop_singular,
 *       joints, pos_err, rot_err, ratio, manip, failed) -> rows done
 * (joint speeds are derived from the joints when asked: ifrecon.feasibility.motion) */
static PyObject *py_track(PyObject *self, PyObject *args)
{
    PyObject *w, *layout, *iwo, *indexo, *qo, *qmo, *chain, *bRo, *bto, *poso, *orio, *timeo;
    PyObject *jo, *peo, *reo, *rao, *mao, *fao;
    int n, stop;
    double sp, so, ss, bR[9], bt[3];
    if (!PyArg_ParseTuple(args, "OOiOOOOOOOOOOpdddOOOOOO", &w, &layout, &n, &iwo, &indexo, &qo,
                          &qmo, &chain, &bRo, &bto, &poso, &orio, &timeo, &stop, &sp, &so, &ss,
                          &jo, &peo, &reo, &rao, &mao, &fao))
        return NULL;
    Bufs B = {.n = 0};
    WS ws;
    Chain c;
    NEED(get_ws(&B, w, layout, n, &ws));
    NEED(get_chain(&B, chain, &c));
    NEED(read_matrix(bRo, 3, 3, bR, "base_R") == 0);
    NEED(read_matrix(bto, 3, 1, bt, "base_t") == 0);
    Py_buffer tb;
    if (PyObject_GetBuffer(timeo, &tb, PyBUF_SIMPLE) < 0) { release(&B); return NULL; }
    Py_ssize_t N = tb.len / 8;
    PyBuffer_Release(&tb);
    int64_t *iw, *index;
    double *q, *qm, *pos, *ori, *time, *joints, *pe, *re, *ra, *ma;
    uint8_t *failed;
    Py_ssize_t nq;
    NEED(get_step(&B, iwo, indexo, qo, qmo, n, &iw, &index, &q, &qm, &nq));
    NEED(check_chain(&c, nq, n));
    NEED(time = arr(&B, timeo, 'd', N, 0, "time"));
    NEED(pos = arr(&B, poso, 'd', 3 * N, 0, "position"));
    NEED(ori = arr(&B, orio, 'd', 4 * N, 0, "orientation"));
    NEED(joints = arr(&B, jo, 'd', (Py_ssize_t)n * N, 1, "joints"));
    NEED(pe = arr(&B, peo, 'd', N, 1, "pos_err"));
    NEED(re = arr(&B, reo, 'd', N, 1, "rot_err"));
    NEED(ra = arr(&B, rao, 'd', N, 1, "ratio"));
    NEED(ma = arr(&B, mao, 'd', N, 1, "manip"));
    NEED(failed = arr(&B, fao, 'B', N, 1, "failed"));
    if (N < 1) { release(&B); return PyLong_FromLong(0); }
    Py_ssize_t done = N;
    Py_BEGIN_ALLOW_THREADS
    double tp[3], tR[9], p[3], R[9], Jb[6 * MAXN], Jw[6 * MAXN];
    double **v = ws.a, *out = v[OUT];
    target(pos, ori, bR, bt, tp, tR);
    frame_kinematics(&c, q, 0, p, R, Jw, n);
    measure_ws(&ws, Jw, p, R, tp, tR);
    memcpy(joints, v[ANGLES], sizeof(double) * n);
    pe[0] = out[0]; re[0] = out[1]; ra[0] = out[2]; ma[0] = out[3];
    for (Py_ssize_t k = 1; k < N; k++) {
        double dt = time[k] - time[k - 1];
        target(pos + 3 * k, ori + 4 * k, bR, bt, tp, tR);
        frame_kinematics(&c, qm, 1, p, R, Jb, n); /* body Jacobian at the midpoint */
        prepare(&ws, Jb, tp, tR, dt);
        if (!integrate_exact(&ws, iw, index, q, qm)) failed[k] = 1;
        frame_kinematics(&c, q, 0, p, R, Jw, n);
        measure_ws(&ws, Jw, p, R, tp, tR);
        memcpy(joints + k * n, v[ANGLES], sizeof(double) * n);
        pe[k] = out[0]; re[k] = out[1]; ra[k] = out[2]; ma[k] = out[3];
        if (stop && (out[0] > sp || out[1] > so || out[2] < ss)) { done = k + 1; break; }
    }
    Py_END_ALLOW_THREADS
    release(&B);
    return PyLong_FromSsize_t(done);
}

/* measure_path(w, layout, n, index, chain, base_R, base_t, position, orientation, joints,
 *              q, pos_err, rot_err, ratio, manip): each row's recorded joints against its
 * pose, singular values warm-started row to row. */
static PyObject *py_measure_path(PyObject *self, PyObject *args)
{
    PyObject *w, *layout, *indexo, *chain, *bRo, *bto, *poso, *orio, *jo, *qo;
    PyObject *peo, *reo, *rao, *mao;
    int n;
    double bR[9], bt[3];
    if (!PyArg_ParseTuple(args, "OOiOOOOOOOOOOOO", &w, &layout, &n, &indexo, &chain, &bRo, &bto,
                          &poso, &orio, &jo, &qo, &peo, &reo, &rao, &mao))
        return NULL;
    Bufs B = {.n = 0};
    WS ws;
    Chain c;
    NEED(get_ws(&B, w, layout, n, &ws));
    NEED(get_chain(&B, chain, &c));
    NEED(read_matrix(bRo, 3, 3, bR, "base_R") == 0);
    NEED(read_matrix(bto, 3, 1, bt, "base_t") == 0);
    Py_buffer pb;
    if (PyObject_GetBuffer(peo, &pb, PyBUF_SIMPLE) < 0) { release(&B); return NULL; }
    Py_ssize_t N = pb.len / 8;
    PyBuffer_Release(&pb);
    int64_t *index;
    double *pos, *ori, *joints, *q, *pe, *re, *ra, *ma;
    NEED(index = arr(&B, indexo, 'q', 2, 0, "index"));
    Py_ssize_t index_len = last_count(&B);
    NEED(pos = arr(&B, poso, 'd', 3 * N, 0, "position"));
    NEED(ori = arr(&B, orio, 'd', 4 * N, 0, "orientation"));
    NEED(joints = arr(&B, jo, 'd', (Py_ssize_t)n * N, 0, "joints"));
    NEED(q = arr(&B, qo, 'd', 1, 1, "q"));
    NEED(check_index(index, index_len, n, last_count(&B)));
    NEED(check_chain(&c, last_count(&B), n));
    NEED(pe = arr(&B, peo, 'd', N, 1, "pos_err"));
    NEED(re = arr(&B, reo, 'd', N, 1, "rot_err"));
    NEED(ra = arr(&B, rao, 'd', N, 1, "ratio"));
    NEED(ma = arr(&B, mao, 'd', N, 1, "manip"));
    Py_BEGIN_ALLOW_THREADS
    double tp[3], tR[9], p[3], R[9], Jw[6 * MAXN], zero[MAXN] = {0};
    double *out = ws.a[OUT];
    for (Py_ssize_t k = 0; k < N; k++) {
        configuration(joints + k * n, zero, 0.0, q, index);
        target(pos + 3 * k, ori + 4 * k, bR, bt, tp, tR);
        frame_kinematics(&c, q, 0, p, R, Jw, n);
        measure_ws(&ws, Jw, p, R, tp, tR);
        pe[k] = out[0]; re[k] = out[1]; ra[k] = out[2]; ma[k] = out[3];
    }
    Py_END_ALLOW_THREADS
    release(&B);
    Py_RETURN_NONE;
}

/* --- the kernels one at a time, on arrays of any shape (for tests and small helpers) */
static int dims2(PyObject *o, int *r, int *c)
{
    Py_buffer b;
    if (PyObject_GetBuffer(o, &b, PyBUF_ND) < 0) return 0;
    if (b.ndim != 2) {
        PyBuffer_Release(&b);
        PyErr_SetString(PyExc_ValueError, "expected a 2-D array");
        return 0;
    }
    *r = (int)b.shape[0]; *c = (int)b.shape[1];
    PyBuffer_Release(&b);
    if (*r < 1 || *c < 1 || *r > MAXN || *c > MAXN) {
        PyErr_SetString(PyExc_ValueError, "matrix size out of range");
        return 0;
    }
    return 1;
}

static PyObject *py_rotation_log(PyObject *self, PyObject *args)
{
    PyObject *Ro, *oo;
    double R[9], *out;
    if (!PyArg_ParseTuple(args, "OO", &Ro, &oo)) return NULL;
    Bufs B = {.n = 0};
    NEED(read_matrix(Ro, 3, 3, R, "R") == 0);
    NEED(out = arr(&B, oo, 'd', 3, 1, "out"));
    rotation_log(R, out);
    release(&B);
    Py_RETURN_NONE;
}

static PyObject *py_pose_error(PyObject *self, PyObject *args)
{
    PyObject *po, *Ro, *tpo, *tRo, *eo;
    double p[3], R[9], tp[3], tR[9], inv_length, work[9], *e;
    if (!PyArg_ParseTuple(args, "OOOOdO", &po, &Ro, &tpo, &tRo, &inv_length, &eo)) return NULL;
    Bufs B = {.n = 0};
    NEED(read_matrix(po, 3, 1, p, "p") == 0);
    NEED(read_matrix(Ro, 3, 3, R, "R") == 0);
    NEED(read_matrix(tpo, 3, 1, tp, "tp") == 0);
    NEED(read_matrix(tRo, 3, 3, tR, "tR") == 0);
    NEED(e = arr(&B, eo, 'd', 6, 1, "e"));
    pose_error(p, R, tp, tR, inv_length, e, work);
    release(&B);
    Py_RETURN_NONE;
}

static PyObject *py_singular_values(PyObject *self, PyObject *args)
{
    PyObject *Jo, *oo, *Vo;
    int m, n;
    if (!PyArg_ParseTuple(args, "OOO", &Jo, &oo, &Vo)) return NULL;
    if (!dims2(Jo, &m, &n)) return NULL;
    if (m > n) { PyErr_SetString(PyExc_ValueError, "J: expected m <= n"); return NULL; }
    Bufs B = {.n = 0};
    double *J, *out, *V, M[MAXN * MAXN], Bm[MAXN * MAXN];
    NEED(J = arr(&B, Jo, 'd', m * n, 0, "J"));
    NEED(out = arr(&B, oo, 'd', m, 1, "out"));
    NEED(V = arr(&B, Vo, 'd', m * m, 1, "V"));
    int sweeps = singular_values(J, m, n, out, V, M, Bm);
    release(&B);
    return PyLong_FromLong(sweeps);
}

static PyObject *py_jparse(PyObject *self, PyObject *args)
{
    PyObject *Jo, *eo, *svo, *Jso, *eso;
    double gamma;
    int m, n;
    if (!PyArg_ParseTuple(args, "OOdOOO", &Jo, &eo, &gamma, &svo, &Jso, &eso)) return NULL;
    if (!dims2(Jo, &m, &n)) return NULL;
    if (m > n) { PyErr_SetString(PyExc_ValueError, "J: expected m <= n"); return NULL; }
    Bufs B = {.n = 0};
    double *J, *e, *sv, *Js, *es, U[MAXN * MAXN], Bm[MAXN * MAXN];
    NEED(J = arr(&B, Jo, 'd', m * n, 0, "J"));
    NEED(e = arr(&B, eo, 'd', m, 0, "e"));
    NEED(sv = arr(&B, svo, 'd', m, 0, "sv"));
    NEED(Js = arr(&B, Jso, 'd', m * n, 1, "Js"));
    NEED(es = arr(&B, eso, 'd', m, 1, "es"));
    int singular = jparse(J, m, n, e, gamma, sv, Js, es, U, Bm);
    release(&B);
    return PyBool_FromLong(singular);
}

static PyObject *py_null_space_projector(PyObject *self, PyObject *args)
{
    PyObject *Jo, *No;
    int m, n;
    if (!PyArg_ParseTuple(args, "OO", &Jo, &No)) return NULL;
    if (!dims2(Jo, &m, &n)) return NULL;
    Bufs B = {.n = 0};
    double *J, *N, C[MAXN * MAXN], Y[MAXN * MAXN];
    NEED(J = arr(&B, Jo, 'd', m * n, 0, "Js"));
    NEED(N = arr(&B, No, 'd', n * n, 1, "N"));
    int ok = null_space_projector(J, m, n, N, C, Y);
    release(&B);
    return PyBool_FromLong(ok);
}

static PyObject *py_box_qp(PyObject *self, PyObject *args)
{
    PyObject *Ho, *go, *loo, *hio, *xo;
    int n, max_iter;
    if (!PyArg_ParseTuple(args, "OOOOOi", &Ho, &go, &loo, &hio, &xo, &max_iter)) return NULL;
    int r, c;
    if (!dims2(Ho, &r, &c)) return NULL;
    if (r != c) { PyErr_SetString(PyExc_ValueError, "H: expected a square matrix"); return NULL; }
    n = r;
    Bufs B = {.n = 0};
    double *H, *g, *lo, *hi, *x, W[MAXN * MAXN], rr[MAXN];
    int64_t at[MAXN], free_[MAXN];
    NEED(H = arr(&B, Ho, 'd', n * n, 0, "H"));
    NEED(g = arr(&B, go, 'd', n, 0, "g"));
    NEED(lo = arr(&B, loo, 'd', n, 0, "lo"));
    NEED(hi = arr(&B, hio, 'd', n, 0, "hi"));
    NEED(x = arr(&B, xo, 'd', n, 1, "x"));
    int status = box_qp(H, n, g, lo, hi, x, at, W, rr, free_, max_iter);
    release(&B);
    return PyLong_FromLong(status);
}

static PyObject *py_polish(PyObject *self, PyObject *args)
{
    settle_vector_state();
    PyObject *Ho, *go, *loo, *hio, *xo, *outo;
    double band, room, ktol;
    if (!PyArg_ParseTuple(args, "OOOOOOddd", &Ho, &go, &loo, &hio, &xo, &outo, &band, &room,
                          &ktol))
        return NULL;
    int r, c;
    if (!dims2(Ho, &r, &c)) return NULL;
    if (r != c || r > MAXN) {
        PyErr_SetString(PyExc_ValueError, "H: expected a square matrix of at most MAX_JOINTS");
        return NULL;
    }
    int n = r;
    Bufs B = {.n = 0};
    double *H, *g, *lo, *hi, *x, *out;
    NEED(H = arr(&B, Ho, 'd', n * n, 0, "H"));
    NEED(g = arr(&B, go, 'd', n, 0, "g"));
    NEED(lo = arr(&B, loo, 'd', n, 0, "lo"));
    NEED(hi = arr(&B, hio, 'd', n, 0, "hi"));
    NEED(x = arr(&B, xo, 'd', n, 0, "x"));
    NEED(out = arr(&B, outo, 'd', n, 1, "out"));
    int status = polish(H, n, g, lo, hi, x, out, band, room, ktol);
    release(&B);
    return PyLong_FromLong(status);
}

static PyObject *py_log6_body(PyObject *self, PyObject *args)
{
    PyObject *po, *Ro, *tpo, *tRo, *xio;
    double p[3], R[9], tp[3], tR[9], work[9], *xi;
    if (!PyArg_ParseTuple(args, "OOOOO", &po, &Ro, &tpo, &tRo, &xio)) return NULL;
    Bufs B = {.n = 0};
    NEED(read_matrix(po, 3, 1, p, "p") == 0);
    NEED(read_matrix(Ro, 3, 3, R, "R") == 0);
    NEED(read_matrix(tpo, 3, 1, tp, "tp") == 0);
    NEED(read_matrix(tRo, 3, 3, tR, "tR") == 0);
    NEED(xi = arr(&B, xio, 'd', 6, 1, "xi"));
    log6_body(p, R, tp, tR, xi, work);
    release(&B);
    Py_RETURN_NONE;
}

static PyObject *py_log_jacobian(PyObject *self, PyObject *args)
{
    PyObject *xio, *Po;
    if (!PyArg_ParseTuple(args, "OO", &xio, &Po)) return NULL;
    Bufs B = {.n = 0};
    double xi[6], *P, A_[36], A2_[36];
    NEED(read_matrix(xio, 6, 1, xi, "xi") == 0);
    NEED(P = arr(&B, Po, 'd', 36, 1, "P"));
    log_jacobian(xi, P, A_, A2_);
    release(&B);
    Py_RETURN_NONE;
}

/* quadprog's form of a box QP's linear terms (it solves min 1/2 x'Hx - a'x, C'x >= b, the
 * box as C = [I, -I]): a = -g and b = [lo, -hi], for n = len(a) variables. */
static PyObject *py_quadprog_terms(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    if (nargs != 5) {
        PyErr_Format(PyExc_TypeError, "quadprog_terms: expected g, lo, hi, a, b; got %zd "
                     "arguments", nargs);
        return NULL;
    }
    Bufs B = {.n = 0};
    double *a, *b, g[MAXN], lo[MAXN], hi[MAXN];
    NEED(a = arr(&B, args[3], 'd', 1, 1, "a"));
    Py_ssize_t n = last_count(&B);
    if (n > MAXN) {
        release(&B);
        PyErr_Format(PyExc_ValueError, "a: expected at most %d items, got %zd", MAXN, n);
        return NULL;
    }
    NEED(b = arr(&B, args[4], 'd', 2 * n, 1, "b"));
    NEED(read_matrix(args[0], (int)n, 1, g, "g") == 0);
    NEED(read_matrix(args[1], (int)n, 1, lo, "lo") == 0);
    NEED(read_matrix(args[2], (int)n, 1, hi, "hi") == 0);
    for (Py_ssize_t i = 0; i < n; i++) {
        a[i] = -g[i];
        b[i] = lo[i];
        b[n + i] = -hi[i];
    }
    release(&B);
    Py_RETURN_NONE;
}

/* ------------------------------------------------------------------ the Step type */
/* One IK stage's step, its arrays taken once: the buffer w and its layout, the int scratch,
 * the configuration index, q and q_mid, and the frame's pose (p, R: Pinocchio's live views
 * of its placement, read through their strides). The phases then read only what changes per
 * step (a Jacobian, the target, an answer): every array argument costs a buffer request,
 * and the module functions' 19 a step were a tenth of a step's instructions. The object
 * keeps the arrays alive and holds their buffers until it is freed. */
typedef struct {
    PyObject_HEAD
    Bufs B;
    WS ws;
    int64_t *iw, *index;
    double *q, *qm;
    Py_buffer *p, *R;
    double tp[3], tR[9]; /* the target of the last prepare or measure given one */
} StepObject;

static void step_dealloc(StepObject *s)
{
    release(&s->B);
    Py_TYPE(s)->tp_free((PyObject *)s);
}

/* a pose view held for the object's life, checked as a `rows` x `cols` float64 array */
static Py_buffer *hold_pose(Bufs *B, PyObject *o, int rows, int cols, const char *what)
{
    Py_buffer *b = &B->b[B->n];
    double probe[9];
    if (PyObject_GetBuffer(o, b, PyBUF_RECORDS_RO) < 0) {
        PyErr_Format(PyExc_TypeError, "%s: expected a float64 array", what);
        return NULL;
    }
    B->n++;
    return copy_matrix(b, rows, cols, probe, what) == 0 ? b : NULL;
}

static PyObject *step_new(PyTypeObject *type, PyObject *args, PyObject *kwds)
{
    PyObject *w, *layout, *iwo, *indexo, *qo, *qmo, *po, *Ro;
    int n;
    static char *kw[] = {"w", "layout", "n", "iw", "index", "q", "q_mid", "p", "R", NULL};
    if (!PyArg_ParseTupleAndKeywords(args, kwds, "OOiOOOOOO", kw, &w, &layout, &n, &iwo,
                                     &indexo, &qo, &qmo, &po, &Ro))
        return NULL;
    StepObject *s = (StepObject *)type->tp_alloc(type, 0);
    if (!s) return NULL;
    s->B.n = 0;
    Py_ssize_t nq;
    if (!get_ws(&s->B, w, layout, n, &s->ws)
        || !get_step(&s->B, iwo, indexo, qo, qmo, n, &s->iw, &s->index, &s->q, &s->qm, &nq)
        || !(s->p = hold_pose(&s->B, po, 3, 1, "p"))
        || !(s->R = hold_pose(&s->B, Ro, 3, 3, "R"))) {
        Py_DECREF(s);
        return NULL;
    }
    /* until a prepare names one, the target is the frame's pose itself */
    copy_matrix(s->p, 3, 1, s->tp, "p");
    copy_matrix(s->R, 3, 3, s->tR, "R");
    return (PyObject *)s;
}

static int nargs_ok(const char *name, Py_ssize_t nargs, Py_ssize_t lo, Py_ssize_t hi)
{
    if (nargs >= lo && nargs <= hi) return 1;
    PyErr_Format(PyExc_TypeError, "Step.%s: expected %zd to %zd arguments, got %zd", name, lo,
                 hi, nargs);
    return 0;
}

/* a float argument (a Python float or int) into *out */
static int float_arg(PyObject *o, double *out)
{
    *out = PyFloat_AsDouble(o);
    return !(*out == -1.0 && PyErr_Occurred());
}

static PyObject *step_prepare(StepObject *s, PyObject *const *args, Py_ssize_t nargs)
{
    double Jb[6 * MAXN], tp[3], tR[9], dt;
    if (!nargs_ok("prepare", nargs, 4, 4) || read_matrix(args[0], 6, s->ws.n, Jb, "J_body") < 0
        || read_matrix(args[1], 3, 1, tp, "tp") < 0 || read_matrix(args[2], 3, 3, tR, "tR") < 0
        || !float_arg(args[3], &dt))
        return NULL;
    memcpy(s->tp, tp, sizeof(tp));
    memcpy(s->tR, tR, sizeof(tR));
    return PyBool_FromLong(prepare(&s->ws, Jb, s->tp, s->tR, dt));
}

static PyObject *step_integrate_exact(StepObject *s, PyObject *const *args, Py_ssize_t nargs)
{
    if (!nargs_ok("integrate_exact", nargs, 0, 0)) return NULL;
    settle_vector_state();
    return PyBool_FromLong(integrate_exact(&s->ws, s->iw, s->index, s->q, s->qm));
}

static PyObject *step_integrate_answer(StepObject *s, PyObject *const *args, Py_ssize_t nargs)
{
    double x[MAXN];
    settle_vector_state();
    if (!nargs_ok("integrate_answer", nargs, 1, 1) || read_matrix(args[0], s->ws.n, 1, x, "x") < 0)
        return NULL;
    return PyLong_FromLong(integrate_answer(&s->ws, x, s->iw, s->index, s->q, s->qm));
}

static PyObject *step_integrate_polished(StepObject *s, PyObject *const *args,
                                         Py_ssize_t nargs)
{
    double x[MAXN], band, room, ktol;
    settle_vector_state();
    if (!nargs_ok("integrate_polished", nargs, 4, 4)
        || read_matrix(args[0], s->ws.n, 1, x, "x") < 0 || !float_arg(args[1], &band)
        || !float_arg(args[2], &room) || !float_arg(args[3], &ktol))
        return NULL;
    return PyLong_FromLong(integrate_polished(&s->ws, x, band, room, ktol, s->iw, s->index, s->q,
                                              s->qm));
}

static PyObject *step_measure(StepObject *s, PyObject *const *args, Py_ssize_t nargs)
{
    double J[6 * MAXN], p[3], R[9], tp[3], tR[9];
    if (nargs != 1 && nargs != 3) {
        PyErr_Format(PyExc_TypeError, "Step.measure: expected J_raw, or J_raw, tp and tR; got "
                     "%zd arguments", nargs);
        return NULL;
    }
    if (read_matrix(args[0], 6, s->ws.n, J, "J_raw") < 0) return NULL;
    if (nargs == 3) {
        if (read_matrix(args[1], 3, 1, tp, "tp") < 0 || read_matrix(args[2], 3, 3, tR, "tR") < 0)
            return NULL;
        memcpy(s->tp, tp, sizeof(tp));
        memcpy(s->tR, tR, sizeof(tR));
    }
    if (copy_matrix(s->p, 3, 1, p, "p") < 0 || copy_matrix(s->R, 3, 3, R, "R") < 0) return NULL;
    measure_ws(&s->ws, J, p, R, s->tp, s->tR);
    Py_RETURN_NONE;
}

static PyMethodDef step_methods[] = {
    {"prepare", (PyCFunction)(void (*)(void))step_prepare, METH_FASTCALL,
     "prepare(J_body, tp, tR, dt) -> bool: the step's QP toward the target (prepare_step)."},
    {"integrate_exact", (PyCFunction)(void (*)(void))step_integrate_exact, METH_FASTCALL,
     "integrate_exact() -> bool: solve exactly and take the step (integrate_exact)."},
    {"integrate_answer", (PyCFunction)(void (*)(void))step_integrate_answer, METH_FASTCALL,
     "integrate_answer(x) -> int: take a solver's answer (integrate_answer)."},
    {"integrate_polished", (PyCFunction)(void (*)(void))step_integrate_polished, METH_FASTCALL,
     "integrate_polished(x, band, room, ktol) -> int: polish an answer, then take it."},
    {"measure", (PyCFunction)(void (*)(void))step_measure, METH_FASTCALL,
     "measure(J_raw[, tp, tR]): the pose's measures against the step's target (measure_step)."},
    {NULL, NULL, 0, NULL},
};

static PyTypeObject StepType = {
    PyVarObject_HEAD_INIT(NULL, 0)
    .tp_name = "ifrecon.ik._ik.Step",
    .tp_basicsize = sizeof(StepObject),
    .tp_dealloc = (destructor)step_dealloc,
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_doc = "Step(w, layout, n, iw, index, q, q_mid, p, R): one IK stage's phases on its "
              "arrays, taken once.",
    .tp_methods = step_methods,
    .tp_new = step_new,
};

static PyMethodDef methods[] = {
    {"prepare_step", py_prepare_step, METH_VARARGS, "Build a step's QP; True when JParse applied."},
    {"integrate_exact", py_integrate_exact, METH_VARARGS, "Solve the QP exactly, take the step."},
    {"integrate_answer", py_integrate_answer, METH_VARARGS, "Take a solver's answer as the step."},
    {"measure_step", py_measure_step, METH_VARARGS, "Store the pose, singular values, errors."},
    {"frame_kinematics", py_frame_kinematics, METH_VARARGS, "A chain frame's pose and Jacobian."},
    {"track", py_track, METH_VARARGS, "Track a pose trajectory; returns the rows done."},
    {"measure_path", py_measure_path, METH_VARARGS, "Measure recorded joints against poses."},
    {"rotation_log", py_rotation_log, METH_VARARGS, "Rotation vector of a rotation matrix."},
    {"pose_error", py_pose_error, METH_VARARGS, "Scaled 6-D pose error, world frame."},
    {"singular_values", py_singular_values, METH_VARARGS, "Singular values, warm-started."},
    {"jparse", py_jparse, METH_VARARGS, "JParse safety Jacobian and task."},
    {"null_space_projector", py_null_space_projector, METH_VARARGS, "Null-space projector."},
    {"box_qp", py_box_qp, METH_VARARGS, "Exact box-constrained QP (active set)."},
    {"polish", py_polish, METH_VARARGS, "Polish an approximate box-QP minimiser (KKT-checked)."},
    {"log6_body", py_log6_body, METH_VARARGS, "Body twist log(T^-1 T_target)."},
    {"log_jacobian", py_log_jacobian, METH_VARARGS, "Left Jacobian inverse of SE(3)."},
    {"quadprog_terms", (PyCFunction)(void (*)(void))py_quadprog_terms, METH_FASTCALL,
     "quadprog_terms(g, lo, hi, a, b): a = -g, b = [lo, -hi]."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_ik",
    "The differential-IK step's arithmetic, compiled C (see ifrecon/ik/kernels.py).", -1,
    methods, NULL, NULL, NULL, NULL,
};

PyMODINIT_FUNC PyInit__ik(void)
{
    if (PyType_Ready(&StepType) < 0) return NULL;
    PyObject *m = PyModule_Create(&module);
    if (m == NULL) return NULL;
    Py_INCREF(&StepType);
    if (PyModule_AddObject(m, "Step", (PyObject *)&StepType) < 0) {
        Py_DECREF(&StepType);
        Py_DECREF(m);
        return NULL;
    }
    if (PyModule_AddIntConstant(m, "SOLVED", SOLVED) < 0
        || PyModule_AddIntConstant(m, "NOT_POSITIVE_DEFINITE", NOT_POSITIVE_DEFINITE) < 0
        || PyModule_AddIntConstant(m, "NOT_OPTIMAL", NOT_OPTIMAL) < 0
        || PyModule_AddIntConstant(m, "N_ARRAYS", N_ARRAYS) < 0
        || PyModule_AddIntConstant(m, "MAX_JOINTS", MAXN) < 0) {
        Py_DECREF(m);
        return NULL;
    }
    return m;
}
