/* The floor of one real-time iteration's linear-quadratic step, in plain C.

   The same problem as ridecontrol's riccati_sweep (src/ridecontrol/kernels/riccati.py): along
   the trajectory (Z, U) with step Jacobians A_k, B_k, minimise the quadratic model of

       J = 1/2 z_N' QT z_N + dt sum_k 1/2 (z_k' Qz z_k + u_k' Qu u_k)

   over du_k = kff_k + K_k dz_k, with mu added to the diagonal of Q_uu. Then roll the LQ
   solution out from dz_0: du_k = kff_k + K_k dz_k, dz_{k+1} = A_k dz_k + B_k du_k.

   Arrays are C-contiguous doubles: A (n, nx, nx), B (n, nx, nu), Z (n+1, nx), U (n, nu),
   QT, Qz (nx, nx), Qu (nu, nu), dz0 (nx); outputs kff (n, nu), K (n, nu, nx), expected (2):
   (sum kff' Q_u, sum kff' Q_uu kff), dZ (n+1, nx), dU (n, nu).

   One source for both versions: sweep_rollout is inlined into rc_floor_5x1 with nx = 5, nu = 1
   as constants (every loop has a known trip count: that is the floor) and into rc_floor with
   the sizes at run time. Each entry point repeats the work `reps` times and writes the wall and
   thread CPU time of each repetition [s] to wall, cpu (reps): the caller's overhead is not in
   them. Returns 0, or k + 1 for the first stage (from the end)
   whose Q_uu is not positive definite, or -1 for sizes over NX_MAX, NU_MAX. */

#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <time.h>

#define NX_MAX 32
#define NU_MAX 8

static inline __attribute__((always_inline)) int
sweep_rollout(int n, int nx, int nu, const double *A, const double *B, const double *Z, const double *U,
              double dt, const double *QT, const double *Qz, const double *Qu, double mu, const double *dz0,
              double *kff, double *K, double *expected, double *dZ, double *dU)
{
    double Vx[NX_MAX], Vxx[NX_MAX * NX_MAX], VA[NX_MAX * NX_MAX], VB[NX_MAX * NU_MAX];
    /* the stage Q-function: Qu_ is its gradient in u (Qu is the cost weight) */
    double Qx[NX_MAX], Qxx[NX_MAX * NX_MAX], Qu_[NU_MAX], Quu[NU_MAX * NU_MAX], Qux[NU_MAX * NX_MAX];
    double L[NU_MAX * NU_MAX], m[NU_MAX], M[NU_MAX * NX_MAX], dz[NX_MAX], next[NX_MAX];
    const double *zN = Z + (long)n * nx;

    /* the final cost's gradient QT z_N and Hessian QT */
    for (int i = 0; i < nx; i++) {
        double acc = 0.0;
        for (int j = 0; j < nx; j++) {
            acc += QT[i * nx + j] * zN[j];
            Vxx[i * nx + j] = QT[i * nx + j];
        }
        Vx[i] = acc;
    }
    expected[0] = 0.0;
    expected[1] = 0.0;
    for (int k = n - 1; k >= 0; k--) {
        const double *Ak = A + (long)k * nx * nx, *Bk = B + (long)k * nx * nu;
        const double *zk = Z + (long)k * nx, *uk = U + (long)k * nu;
        double *kk = kff + (long)k * nu, *Kk = K + (long)k * nu * nx;
        /* VA = V_xx A, VB = V_xx B */
        for (int i = 0; i < nx; i++) {
            for (int j = 0; j < nx; j++) {
                double acc = 0.0;
                for (int q = 0; q < nx; q++)
                    acc += Vxx[i * nx + q] * Ak[q * nx + j];
                VA[i * nx + j] = acc;
            }
            for (int j = 0; j < nu; j++) {
                double acc = 0.0;
                for (int q = 0; q < nx; q++)
                    acc += Vxx[i * nx + q] * Bk[q * nu + j];
                VB[i * nu + j] = acc;
            }
        }
        /* Q_x = dt Qz z_k + A' V_x, Q_xx = dt Qz + A' V_xx A */
        for (int i = 0; i < nx; i++) {
            double lx = 0.0, acc = 0.0;
            for (int q = 0; q < nx; q++) {
                lx += Qz[i * nx + q] * zk[q];
                acc += Ak[q * nx + i] * Vx[q];
            }
            Qx[i] = lx * dt + acc;
            for (int j = 0; j < nx; j++) {
                double h = dt * Qz[i * nx + j];
                for (int q = 0; q < nx; q++)
                    h += Ak[q * nx + i] * VA[q * nx + j];
                Qxx[i * nx + j] = h;
            }
        }
        /* Q_u = dt Qu u_k + B' V_x, Q_uu = dt Qu + B' V_xx B + mu I, Q_ux = B' V_xx A */
        for (int i = 0; i < nu; i++) {
            double lu = 0.0, acc = 0.0;
            for (int q = 0; q < nu; q++)
                lu += Qu[i * nu + q] * uk[q];
            for (int q = 0; q < nx; q++)
                acc += Bk[q * nu + i] * Vx[q];
            Qu_[i] = lu * dt + acc;
            for (int j = 0; j < nu; j++) {
                double h = dt * Qu[i * nu + j];
                for (int q = 0; q < nx; q++)
                    h += Bk[q * nu + i] * VB[q * nu + j];
                Quu[i * nu + j] = h + (i == j ? mu : 0.0);
            }
            for (int j = 0; j < nx; j++) {
                double h = 0.0;
                for (int q = 0; q < nx; q++)
                    h += Bk[q * nu + i] * VA[q * nx + j];
                Qux[i * nx + j] = h;
            }
        }
        /* Cholesky Q_uu = L L', then [kff K] = -Q_uu^{-1} [Q_u Q_ux] */
        for (int i = 0; i < nu; i++)
            for (int j = 0; j <= i; j++) {
                double acc = Quu[i * nu + j];
                for (int q = 0; q < j; q++)
                    acc -= L[i * nu + q] * L[j * nu + q];
                if (i == j) {
                    if (!(acc > 0.0))
                        return k + 1;
                    L[i * nu + i] = sqrt(acc);
                } else {
                    L[i * nu + j] = acc / L[j * nu + j];
                }
            }
        for (int c = 0; c <= nx; c++) { /* column 0: kff, columns 1..nx: K */
            double col[NU_MAX];
            for (int i = 0; i < nu; i++) {
                double acc = -(c == 0 ? Qu_[i] : Qux[i * nx + c - 1]);
                for (int q = 0; q < i; q++)
                    acc -= L[i * nu + q] * col[q];
                col[i] = acc / L[i * nu + i];
            }
            for (int i = nu - 1; i >= 0; i--) {
                double acc = col[i];
                for (int q = i + 1; q < nu; q++)
                    acc -= L[q * nu + i] * col[q];
                col[i] = acc / L[i * nu + i];
            }
            for (int i = 0; i < nu; i++) {
                if (c == 0)
                    kk[i] = col[i];
                else
                    Kk[i * nx + c - 1] = col[i];
            }
        }
        /* the value function with the model's own Q_uu:
           V_x = Q_x + K' (Q_uu kff + Q_u) + Q_ux' kff, V_xx = Q_xx + K' (Q_uu K + Q_ux) + Q_ux' K */
        for (int i = 0; i < nu; i++)
            Quu[i * nu + i] -= mu;
        for (int q = 0; q < nu; q++) {
            double acc = Qu_[q];
            for (int r = 0; r < nu; r++)
                acc += Quu[q * nu + r] * kk[r];
            m[q] = acc;
            for (int j = 0; j < nx; j++) {
                double h = Qux[q * nx + j];
                for (int r = 0; r < nu; r++)
                    h += Quu[q * nu + r] * Kk[r * nx + j];
                M[q * nx + j] = h;
            }
        }
        for (int i = 0; i < nx; i++) {
            double acc = Qx[i];
            for (int q = 0; q < nu; q++)
                acc += Kk[q * nx + i] * m[q] + Qux[q * nx + i] * kk[q];
            Vx[i] = acc;
            for (int j = 0; j < nx; j++) {
                double h = Qxx[i * nx + j];
                for (int q = 0; q < nu; q++)
                    h += Kk[q * nx + i] * M[q * nx + j] + Qux[q * nx + i] * Kk[q * nx + j];
                Vxx[i * nx + j] = h;
            }
        }
        for (int i = 0; i < nx; i++) /* keep V_xx symmetric against round-off */
            for (int j = 0; j < i; j++) {
                double s = 0.5 * (Vxx[i * nx + j] + Vxx[j * nx + i]);
                Vxx[i * nx + j] = s;
                Vxx[j * nx + i] = s;
            }
        for (int i = 0; i < nu; i++) {
            expected[0] += kk[i] * Qu_[i];
            for (int j = 0; j < nu; j++)
                expected[1] += kk[i] * Quu[i * nu + j] * kk[j];
        }
    }
    /* the forward rollout of the LQ solution */
    for (int i = 0; i < nx; i++)
        dz[i] = dz0[i];
    for (int k = 0; k < n; k++) {
        const double *Ak = A + (long)k * nx * nx, *Bk = B + (long)k * nx * nu;
        const double *kk = kff + (long)k * nu, *Kk = K + (long)k * nu * nx;
        double *du = dU + (long)k * nu;
        for (int i = 0; i < nx; i++)
            dZ[(long)k * nx + i] = dz[i];
        for (int i = 0; i < nu; i++) {
            double acc = kk[i];
            for (int j = 0; j < nx; j++)
                acc += Kk[i * nx + j] * dz[j];
            du[i] = acc;
        }
        for (int i = 0; i < nx; i++) {
            double acc = 0.0;
            for (int j = 0; j < nx; j++)
                acc += Ak[i * nx + j] * dz[j];
            for (int j = 0; j < nu; j++)
                acc += Bk[i * nu + j] * du[j];
            next[i] = acc;
        }
        for (int i = 0; i < nx; i++)
            dz[i] = next[i];
    }
    for (int i = 0; i < nx; i++)
        dZ[(long)n * nx + i] = dz[i];
    return 0;
}

static inline long long now_ns(clockid_t clock)
{
    struct timespec t;
    clock_gettime(clock, &t);
    return 1000000000LL * t.tv_sec + t.tv_nsec;
}

/* Each repetition timed on its own, with the clocks (and in the order) of ridecontrol's
   mpc_closed_loop, so that medians per call compare with its per-sample times; the memory
   clobber between repetitions keeps the compiler from merging or dropping them. */
#define REPEAT(call)                                                                                          \
    int status = 0;                                                                                           \
    for (int r = 0; r < reps; r++) {                                                                          \
        long long w0 = now_ns(CLOCK_MONOTONIC), c0 = now_ns(CLOCK_THREAD_CPUTIME_ID);                         \
        status = call;                                                                                        \
        __asm__ __volatile__("" ::: "memory");                                                                \
        wall[r] = 1e-9 * (double)(now_ns(CLOCK_MONOTONIC) - w0);                                              \
        cpu[r] = 1e-9 * (double)(now_ns(CLOCK_THREAD_CPUTIME_ID) - c0);                                       \
    }                                                                                                         \
    return status;

int rc_floor_5x1(int n, const double *A, const double *B, const double *Z, const double *U, double dt,
                 const double *QT, const double *Qz, const double *Qu, double mu, const double *dz0, double *kff,
                 double *K, double *expected, double *dZ, double *dU, int reps, double *wall, double *cpu)
{
    REPEAT(sweep_rollout(n, 5, 1, A, B, Z, U, dt, QT, Qz, Qu, mu, dz0, kff, K, expected, dZ, dU))
}

int rc_floor(int n, int nx, int nu, const double *A, const double *B, const double *Z, const double *U, double dt,
             const double *QT, const double *Qz, const double *Qu, double mu, const double *dz0, double *kff,
             double *K, double *expected, double *dZ, double *dU, int reps, double *wall, double *cpu)
{
    if (nx > NX_MAX || nu > NU_MAX)
        return -1;
    REPEAT(sweep_rollout(n, nx, nu, A, B, Z, U, dt, QT, Qz, Qu, mu, dz0, kff, K, expected, dZ, dU))
}
