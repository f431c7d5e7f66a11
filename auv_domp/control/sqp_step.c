/* One control step of the Gauss-Newton SQP over the torques, in one native call
 * (auv_domp/control/native.py).
 *
 * Compiled after the CasADi-generated functions of the vehicle's model, in the same
 * translation unit:
 *   auv_domp_stage(x, N, w, c) -> (x_next, A = dx_next/dx (4x4), B = dx_next/dN (4x1))
 *   auv_domp_target(w, c)      -> (x_t (4), N_t, ok)   the offset-free steady state
 *   auv_domp_F(x, N, w, c)     -> x_next                the stage alone (RTI's prediction,
 *                                                          a solve's last point)
 *   auv_domp_stage_hessian(x, N, w, c, l) -> H (5x5)    d2(l'x_next)/d[x; N]2
 * with c the model's AUV_DOMP_NPAR scheduled inputs (the surge speed u; for the vertical
 * plane also the leg's pitch). Soft state bounds (the vertical plane's pitch limit and depth
 * envelope) add rho |x_i - clip(x_i, lo, hi)|^2 per stage: their gradient joins the state
 * cost's, and rho joins Q in the Gauss-Newton Hessian where a state is beyond its bound.
 * Everything else is here: the warm start's shift, the target, the cost and its exact
 * gradient by an adjoint pass (evaluate), the box QP of the torques by projected Newton
 * steps whose Newton directions and Hessian products run by stages (a Riccati recursion,
 * O(Np) per iteration, as HPIPM does; the held tail torque a fifth state), the Armijo line
 * search, a KKT-based convergence test (and one on the steps' contraction: converged_after),
 * the time budget, and the cold start from three guesses. From the iteration
 * cfg[C_EXACT_FROM] of a solve on (0: never) the QP takes the exact Hessian where it is
 * positive definite: each stage's second derivatives of l'F_i (the adjoint of x_{i+1} from
 * the gradient's backward pass) join its blocks in the same recursions (stage_back,
 * riccati_quad, riccati_product), as an exact-Hessian Riccati SQP does; for large
 * residuals, where Gauss-Newton converges at a rate near 1. With a rate limit (|N_0 -
 * N_prev|, |N_{i+1} - N_i| <= move) the QP's variables are the moves, a box again, and the
 * torque bound becomes the general constraint: move_qp keeps it by an augmented Lagrangian
 * whose inner problems run the same projected Newton steps, their directions by a Riccati
 * recursion with the previous torque as a fifth state.
 * No allocation: the caller hands over one work array of auv_domp_work_size(Np, Nc) doubles.
 *
 * Matrices are column-major, as CasADi writes them.
 */

#include <math.h>
#include <string.h>
#include <time.h>

#define NX 4

#ifndef AUV_DOMP_NPAR
#define AUV_DOMP_NPAR 1
#endif

/* Four doubles in one vector register (GCC and Clang vector extensions; a machine without
 * 256-bit registers gets pairs). Loads and stores through memcpy: the work array is only
 * 8-byte aligned, and a vector built in scalars and reloaded whole stalls the store
 * forwarding. */
typedef double vec4 __attribute__((vector_size(NX * sizeof(double))));

static inline vec4 load4(const double *a) {
  vec4 v;
  memcpy(&v, a, sizeof(v));
  return v;
}

static inline void store4(double *a, vec4 v) { memcpy(a, &v, sizeof(v)); }

enum { OK = 0, MAX_ITER = 1, QP_FAILED = 2, LINE_SEARCH_FAILED = 3, BUDGET = 4,
       NOT_FINITE = 5 };

/* cfg layout (doubles). */
enum { C_NP, C_NC, C_MAX_ITER, C_R, C_Q /* 4 */, C_P = C_Q + 4 /* 16 */, C_KKT_TOL = C_P + 16,
       C_STEP_TOL, C_BUDGET, C_OFFSET_FREE, C_RTI, C_SOFT, C_EXACT_FROM, C_SIZE };

typedef struct {
  int Np, Nc, max_iter, rti;
  double R, Q[NX], P[NX * NX], kkt_tol, step_tol;
  double budget, start;
  const double *x0, *w, *x_t, *N_t;
  double par[AUV_DOMP_NPAR], N_max;
  double soft, lo[NX], hi[NX];  /* soft state bounds, weight rho (0: none) */
  double move, prev;  /* rate limit: largest move per period, N m (0: none); the last
                       * command, N m (NAN: unknown, the first move free) */
  /* scratch */
  double *g, *X, *d, *grad, *dir, *trial, *step, *gt, *Xt;
  double *As, *Bs, *DX;  /* per stage: A_i, B_i, x_{i+1} - x_t */
  double *G, *QX;  /* per stage: the stage cost's gradient at x_{i+1}; per state x_i its
                    * Gauss-Newton weight (Q, plus rho beyond a soft bound) */
  double *LAM, *HS;  /* per stage: the adjoint of x_{i+1} at the last point evaluated, and
                      * the second derivatives (5 x 5) of l_{i+1}'F_i in [x_i; N_i] */
  int exact_from, exact;  /* the iteration of a solve from which the QP takes the exact
                           * Hessian (0: never); whether this one does */
  double M[(NX + 1) * (NX + 1)];  /* the QP's cost-to-go of [dx_Nc; held torque] */
  double *K, *kff, *DXQ;  /* the QP's gains (4 Nc, Nc) and states (4 (Np + 1)) */
  int *free_mask;
  double *mv, *mt, *lam_hi, *lam_lo, *wt, *dd, *hd, *K5, *rho_weight;  /* move_qp: moves, trial moves,
                     * the bound's multipliers, penalty weights, deviations, H d + g, gains */
  long evaluations, qp_iterations;  /* work counters, reported in out[4], out[5] */
} Problem;

static double now(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double) ts.tv_sec + 1e-9 * (double) ts.tv_nsec;
}

long long auv_domp_work_size(int Np, int Nc) {
  /* g, gt (2), d, grad, dir, trial, step, U guesses (2): 10 Nc; QP gains 5 Nc; free mask
   * Nc (as doubles); Xt, QP states: 8 (Np + 1); stage targets: 5 Np; stage terms A, B, dx:
   * 24 Np; stage gradients and weights: 4 Np + 4 (Np + 1). */
  /* move_qp: moves, trial, two multipliers, weights, deviations, H d (7 Nc), gains 5 Nc,
   * its penalty's weight. */
  /* The exact Hessian: adjoints 4 Np, second derivatives 25 Np. */
  return 28LL * Nc + 1 + 2LL * NX * (Np + 1) + 5LL * Np + (NX * NX + 2LL * NX) * Np
         + NX * Np + NX * (Np + 1LL) + 29LL * Np + 64;
}

/* The adjoint one stage back, l <- gx + A' l: from the gradient of the cost from x_{i+1} on
 * (l) to that from x_i on, gx the gradient of x_i's own cost (Q dx, and the soft bounds'). */
static void adjoint_back(const double *A, const double *gx, double *l) {
  double ln[NX];
  for (int c = 0; c < NX; ++c) {
    double acc = gx[c];
    for (int r = 0; r < NX; ++r) acc += A[r + NX * c] * l[r];
    ln[c] = acc;
  }
  memcpy(l, ln, sizeof(ln));
}

/* Cost, exact gradient and predicted states of the torques U; the stage Jacobians are kept
 * (As, Bs) for the QP at this point. The forward pass evaluates the stages; a backward pass
 * of the adjoint l (the gradient of the state cost from x_{i+1} on) gives the gradient.
 * Without jacobians, the cost and the states alone, by the stage map (a solve's last point,
 * which needs no QP: in the vertical plane 227 operations a stage against 790 with the
 * Jacobians, and no backward pass; g and the kept Jacobians are then not this point's). */
static int evaluate_at(Problem *p, const double *U, double *cost, double *g, double *X,
                       int jacobians) {
  const int Np = p->Np, Nc = p->Nc;
  p->evaluations++;
  double *As = p->As, *Bs = p->Bs, *DX = p->DX;
  memset(g, 0, sizeof(double) * Nc);
  memcpy(X, p->x0, sizeof(double) * NX);
  double total = 0.0;
  for (int i = 0; i < Np; ++i) {
    const int k = i < Nc ? i : Nc - 1;
    const double N = U[k];
    const double *arg[4] = {X + NX * i, &N, p->w, p->par};
    double *res[3] = {X + NX * (i + 1), As + NX * NX * i, Bs + NX * i};
    long long iw[AUV_DOMP_STAGE_IW + AUV_DOMP_F_IW + 1];
    double wk[AUV_DOMP_STAGE_WORK + AUV_DOMP_F_WORK + 1];
    if (jacobians ? auv_domp_stage(arg, res, iw, wk, 0) : auv_domp_F(arg, res, iw, wk, 0))
      return NOT_FINITE;
    const double *xt = p->x_t + NX * i, *xn = X + NX * (i + 1);
    double *dx = DX + NX * i, *gx = p->G + NX * i, *qx = p->QX + NX * (i + 1);
    for (int r = 0; r < NX; ++r) {
      dx[r] = xn[r] - xt[r];
      total += p->Q[r] * dx[r] * dx[r];
      gx[r] = p->Q[r] * dx[r];
      qx[r] = p->Q[r];
    }
    if (p->soft > 0.0) {
      for (int r = 0; r < NX; ++r) {
        /* fmin(fmax(.)) inline: two libm calls per state and stage, about 1 % of the
         * vertical step in a profile (the cost is NaN for a NaN state either way, through
         * dx). */
        const double above = xn[r] > p->lo[r] ? xn[r] : p->lo[r];
        const double excess = xn[r] - (above < p->hi[r] ? above : p->hi[r]);
        if (excess != 0.0) {
          total += p->soft * excess * excess;
          gx[r] += p->soft * excess;
          qx[r] += p->soft;
        }
      }
    }
    const double du = N - p->N_t[i];
    total += p->R * du * du;
    g[k] += p->R * du;
  }
  /* Terminal cost |x_Np - x_t|_P^2 on the last stage's target. */
  const double *dxN = DX + NX * (Np - 1);
  double l[NX];
  for (int r = 0; r < NX; ++r) {
    double acc = 0.0;
    for (int c = 0; c < NX; ++c) acc += p->P[r + NX * c] * dxN[c];
    total += dxN[r] * acc;
    l[r] = acc + p->G[NX * (Np - 1) + r];
  }
  /* Backward: at stage i, l belongs to x_{i+1}. */
  for (int i = Np - 1; i >= 0 && jacobians; --i) {
    const double *A = As + NX * NX * i, *B = Bs + NX * i;
    memcpy(p->LAM + NX * i, l, sizeof(l));
    double gb = 0.0;
    for (int r = 0; r < NX; ++r) gb += B[r] * l[r];
    g[i < Nc ? i : Nc - 1] += gb;
    if (i == 0) break;
    adjoint_back(A, p->G + NX * (i - 1), l);
  }
  *cost = 0.5 * total;
  if (!isfinite(*cost)) return NOT_FINITE;
  return OK;
}

static int evaluate(Problem *p, const double *U, double *cost, double *g, double *X) {
  return evaluate_at(p, U, cost, g, X, 1);
}

/* The QP of the torque deviations d at a Gauss-Newton point, by stages: dx_{i+1} = A_i dx_i
 * + B_i d_k(i) from dx_0 = 0, 0.5 d'Hd = 0.5 sum_i (|dx_{i+1}|_Q^2 + R d_k(i)^2) +
 * 0.5 |dx_Np|_P^2 (the Gauss-Newton Hessian of the condensed problem, never formed: forming
 * it costs Np Nc and its factor Nc^3 / 6 per projected Newton iteration, the recursion Np).
 * The torque held over the tail (stages Nc .. Np - 1) is a fifth state there: riccati_tail
 * runs its cost-to-go M back to stage Nc once per Gauss-Newton point. */

/* The linearised stage, xn = A x + B u (xn may be x). */
static void linear_step(const double *A, const double *B, const double *x, double u,
                        double *xn) {
  store4(xn, load4(A) * x[0] + load4(A + NX) * x[1] + load4(A + 2 * NX) * x[2] +
                 load4(A + 3 * NX) * x[3] + load4(B) * u);
}

/* One stage back through x_{i+1} = A x_i + B u of the cost-to-go 0.5 z'[P m; m' m_uu]z of
 * z = [x_{i+1}; u] (P with leading dimension ld), with 0.5 x_i'Q x_i added: the blocks of
 * [x_i; u], Q + A'PA (xx, 4 x 4) and A'(PB + m) (xu); returns B'PB + 2 B'm + m_uu. */
static double stage_back(const double *P, int ld, const double *m, double m_uu,
                         const double *A, const double *B, const double *Q, const double *H,
                         double *xx, double *xu) {
  double PA[NX * NX], PBm[NX], uu = m_uu;
  for (int c = 0; c < NX; ++c)
    for (int r = 0; r < NX; ++r) {
      double acc = 0.0;
      for (int k = 0; k < NX; ++k) acc += P[r + ld * k] * A[k + NX * c];
      PA[r + NX * c] = acc;
    }
  for (int r = 0; r < NX; ++r) {
    double acc = m[r];
    for (int k = 0; k < NX; ++k) acc += P[r + ld * k] * B[k];
    PBm[r] = acc;
    uu += B[r] * (acc + m[r]);
  }
  for (int c = 0; c < NX; ++c) {
    for (int r = 0; r < NX; ++r) {
      double acc = r == c ? Q[r] : 0.0;
      for (int k = 0; k < NX; ++k) acc += A[k + NX * r] * PA[k + NX * c];
      xx[r + NX * c] = acc;
    }
    double acc = 0.0;
    for (int k = 0; k < NX; ++k) acc += A[k + NX * c] * PBm[k];
    xu[c] = acc;
  }
  if (H) {  /* the stage's second-order terms (exact Hessian) */
    for (int c = 0; c < NX; ++c) {
      for (int r = 0; r < NX; ++r) xx[r + NX * c] += H[r + (NX + 1) * c];
      xu[c] += H[c + (NX + 1) * NX];
    }
    uu += H[NX + (NX + 1) * NX];
  }
  return uu;
}

/* The stage's second-order terms, or NULL when the QP takes the Gauss-Newton Hessian. */
static const double *stage_hessian(const Problem *p, int i) {
  return p->exact ? p->HS + (NX + 1) * (NX + 1) * i : NULL;
}

/* The second derivatives of l_{i+1}'F_i at the point last evaluated (states X, torques U);
 * NOT_FINITE from a library built without them (AUV_DOMP_HESS_WORK undefined). */
static int stage_hessians(Problem *p, const double *U) {
#ifndef AUV_DOMP_HESS_WORK
  (void) p, (void) U;
  return NOT_FINITE;
#else
  for (int i = 0; i < p->Np; ++i) {
    const double N = U[i < p->Nc ? i : p->Nc - 1];
    const double *arg[5] = {p->X + NX * i, &N, p->w, p->par, p->LAM + NX * i};
    double *res[1] = {p->HS + (NX + 1) * (NX + 1) * i};
    long long iw[AUV_DOMP_HESS_IW + 1];
    double wk[AUV_DOMP_HESS_WORK + 1];
    if (auv_domp_stage_hessian(arg, res, iw, wk, 0)) return NOT_FINITE;
  }
  return OK;
#endif
}

/* M of z = [dx_Nc; d_{Nc-1}] (5 x 5, column-major): blockdiag(Q + P, 0) at Np, then
 * M <- Phi' M Phi + blockdiag(Q, R) with Phi = [A B; 0 1] back over the tail. */
static void riccati_tail(Problem *p) {
  enum { NZ = NX + 1 };
  double *M = p->M;
  memset(M, 0, sizeof(p->M));
  for (int r = 0; r < NX; ++r)
    for (int c = 0; c < NX; ++c)
      M[r + NZ * c] = p->P[r + NX * c] + (r == c ? p->QX[NX * p->Np + r] : 0.0);
  for (int i = p->Np - 1; i >= p->Nc; --i) {
    double xx[NX * NX], xu[NX];
    const double uu = stage_back(M, NZ, M + NZ * NX, M[NX + NZ * NX], p->As + NX * NX * i,
                                 p->Bs + NX * i, p->QX + NX * i, stage_hessian(p, i), xx, xu);
    for (int c = 0; c < NX; ++c) {
      for (int r = 0; r < NX; ++r) M[r + NZ * c] = xx[r + NX * c];
      M[NX + NZ * c] = M[c + NZ * NX] = xu[c];
    }
    M[NX + NZ * NX] = uu + p->R;
  }
}

/* The Newton direction of the QP with gradient grad at the current point, over the free
 * torques (free_mask; the others stay): backward the cost-to-go 0.5 dx'P dx + pl'dx of each
 * stage and the gains d_i = K_i'dx_i + kff_i, forward the torques. 0 if not positive. */
static int riccati_newton(Problem *p, const double *grad, double *dir) {
  enum { NZ = NX + 1 };
  const int Nc = p->Nc;
  /* At stage Nc - 1 the cost-to-go is M's (the held tail's); before it, P's alone. */
  const double zero[NX] = {0.0, 0.0, 0.0, 0.0};
  double P[NX * NX], pl[NX] = {0.0, 0.0, 0.0, 0.0};
  const double *next_P = p->M, *m = p->M + NZ * NX;
  int ld = NZ;
  double m_uu = p->M[NX + NZ * NX];
  for (int i = Nc - 1; i >= 0; --i) {
    const double *A = p->As + NX * NX * i, *B = p->Bs + NX * i;
    double xx[NX * NX], b[NX];  /* b: the coupling of this torque with dx_i */
    const double s = p->R + stage_back(next_P, ld, m, m_uu, A, B, p->QX + NX * i,
                                       stage_hessian(p, i), xx, b);
    double c = grad[i], pn[NX];
    for (int r = 0; r < NX; ++r) c += B[r] * pl[r];
    for (int col = 0; col < NX; ++col) {
      double acc = 0.0;
      for (int k = 0; k < NX; ++k) acc += A[k + NX * col] * pl[k];
      pn[col] = acc;
    }
    double *K = p->K + NX * i;
    if (p->free_mask[i]) {
      if (!(s > 0.0)) return 0;
      const double kff = -c / s;
      p->kff[i] = kff;
      for (int r = 0; r < NX; ++r) {
        K[r] = -b[r] / s;
        pn[r] += b[r] * kff;
        for (int col = 0; col < NX; ++col) xx[r + NX * col] -= b[r] * b[col] / s;
      }
    } else {
      p->kff[i] = 0.0;
      memset(K, 0, sizeof(double) * NX);
    }
    memcpy(P, xx, sizeof(P));
    memcpy(pl, pn, sizeof(pl));
    next_P = P, ld = NX, m = zero, m_uu = 0.0;
  }
  double dx[NX] = {0.0, 0.0, 0.0, 0.0};
  for (int i = 0; i < Nc; ++i) {
    const double *A = p->As + NX * NX * i, *B = p->Bs + NX * i, *K = p->K + NX * i;
    double u = p->kff[i];
    for (int r = 0; r < NX; ++r) u += K[r] * dx[r];
    dir[i] = u;
    linear_step(A, B, dx, u, dx);
  }
  return 1;
}

/* The stage's second-order term [x; u]'H[x; u] (H 5 x 5); with gx, gu non-NULL also its half
 * gradient H[x; u] added to them. */
static double second_order(const double *H, const double *x, double u, double *gx,
                           double *gu) {
  enum { NZ = NX + 1 };
  const double z[NZ] = {x[0], x[1], x[2], x[3], u};
  double value = 0.0;
  for (int r = 0; r < NZ; ++r) {
    double acc = 0.0;
    for (int c = 0; c < NZ; ++c) acc += H[r + NZ * c] * z[c];
    value += z[r] * acc;
    if (gx && r < NX) gx[r] += acc;
    if (gu && r == NX) *gu += acc;
  }
  return value;
}

/* The deviations of the states under torque deviations v (DXQ), and v'Hv. */
static double riccati_quad(Problem *p, const double *v) {
  const int Np = p->Np, Nc = p->Nc;
  double *dx = p->DXQ, quad = 0.0;
  memset(dx, 0, sizeof(double) * NX);
  for (int i = 0; i < Np; ++i) {
    const int k = i < Nc ? i : Nc - 1;
    const double *A = p->As + NX * NX * i, *B = p->Bs + NX * i, *x = dx + NX * i;
    double *xn = dx + NX * (i + 1);
    linear_step(A, B, x, v[k], xn);
    const double *qx = p->QX + NX * (i + 1);
    for (int r = 0; r < NX; ++r) quad += qx[r] * xn[r] * xn[r];
    quad += p->R * v[k] * v[k];
    const double *H = stage_hessian(p, i);
    if (H) quad += second_order(H, x, v[k], NULL, NULL);
  }
  const double *xN = dx + NX * Np;
  for (int r = 0; r < NX; ++r)
    for (int c = 0; c < NX; ++c) quad += xN[r] * p->P[r + NX * c] * xN[c];
  return quad;
}

/* Hv: riccati_quad's states forward, the adjoint back; returns v'Hv. */
static double riccati_product(Problem *p, const double *v, double *Hv) {
  const int Np = p->Np, Nc = p->Nc;
  const double quad = riccati_quad(p, v);
  const double *dx = p->DXQ, *xN = dx + NX * Np;
  double l[NX];
  for (int r = 0; r < NX; ++r) {
    double acc = p->QX[NX * Np + r] * xN[r];
    for (int c = 0; c < NX; ++c) acc += p->P[r + NX * c] * xN[c];
    l[r] = acc;
  }
  memset(Hv, 0, sizeof(double) * Nc);
  for (int i = Np - 1; i >= 0; --i) {
    const int k = i < Nc ? i : Nc - 1;
    const double *A = p->As + NX * NX * i, *B = p->Bs + NX * i, *x = dx + NX * i;
    Hv[k] += p->R * v[k] + B[0] * l[0] + B[1] * l[1] + B[2] * l[2] + B[3] * l[3];
    double gx[NX];
    const double *qx = p->QX + NX * i;
    for (int r = 0; r < NX; ++r) gx[r] = qx[r] * x[r];
    const double *H = stage_hessian(p, i);
    if (H) second_order(H, x, v[k], gx, Hv + k);
    adjoint_back(A, gx, l);
  }
  return quad;
}

static int binding(double d, double lo, double hi, double gr) {
  return (d <= lo && gr > 0.0) || (d >= hi && gr < 0.0);
}

/* min 0.5 d'Hd + g'd, lo <= d <= hi (lo <= 0 <= hi), by projected Newton steps
 * (Bertsekas 1982): many bounds can change per iteration. H as riccati_tail left it for this
 * point. 1 when solved. */
static int box_qp(Problem *p, const double *g, const double *lo,
                  const double *hi, double *d) {
  const int n = p->Nc;
  double gmax = 0.0;
  for (int i = 0; i < n; ++i) gmax = fmax(gmax, fabs(g[i]));
  const double scale = 1e-10 * (1.0 + gmax);
  double value = 0.0;
  memset(d, 0, sizeof(double) * n);
  for (int it = 0; it < 100; ++it) {
    p->qp_iterations++;
    double pg = 0.0;
    if (it > 0) riccati_product(p, d, p->grad);  /* H d; nothing to add at d = 0 */
    for (int i = 0; i < n; ++i) {
      const double acc = it > 0 ? g[i] + p->grad[i] : g[i];
      p->grad[i] = acc;
      if (!binding(d[i], lo[i], hi[i], acc)) pg = fmax(pg, fabs(acc));
    }
    if (pg <= scale) return 1;
    for (int i = 0; i < n; ++i) p->free_mask[i] = !binding(d[i], lo[i], hi[i], p->grad[i]);
    if (!riccati_newton(p, p->grad, p->dir)) return 0;
    double alpha = 1.0, trial_value = value;
    for (;;) {
      double lin = 0.0, quad;
      for (int i = 0; i < n; ++i) {
        double t = d[i] + alpha * p->dir[i];
        t = t < lo[i] ? lo[i] : (t > hi[i] ? hi[i] : t);
        p->trial[i] = t;
      }
      double *step = p->step;
      for (int i = 0; i < n; ++i) step[i] = p->trial[i] - d[i];
      for (int i = 0; i < n; ++i) lin += p->grad[i] * step[i];
      quad = riccati_quad(p, step);
      trial_value = value + lin + 0.5 * quad;
      if (trial_value <= value + 1e-4 * lin || alpha < 1e-12) break;
      alpha *= 0.5;
    }
    memcpy(d, p->trial, sizeof(double) * n);
    value = trial_value;
  }
  return 0;
}

/* -- The rate limit: the moves as the variables -------------------------------------------
 * The torque deviations d = L m (d_k = m_0 + ... + m_k) of the moves m; the rate limit bounds
 * each move (a box), the torque bound |U + d| <= N_max is the general constraint. */

/* The moves' gradient of a gradient over the torques: gm_j = g_j + ... + g_{Nc-1}. */
static void suffix_sums(const double *g, double *gm, int n) {
  double acc = 0.0;
  for (int j = n - 1; j >= 0; --j) gm[j] = acc += g[j];
}

static void prefix_sums(const double *m, double *d, int n) {
  double acc = 0.0;
  for (int k = 0; k < n; ++k) d[k] = acc += m[k];
}

/* The Newton direction over the free moves (free_mask; the others stay) of
 * 0.5 d'(H + diag(wt)) d + grad'd with d = L m: a Riccati recursion on z_i = [dx_i; d_{i-1}]
 * (the previous torque deviation a fifth state, zero at i = 0 since the last command is
 * given), z_{i+1} = Phi (z_i + e_5 m_i) with Phi = [A B; 0 1]: the move adds to the torque
 * before the stage. The stage's torque d_i is z_{i+1}'s fifth entry, so its weight R + wt_i
 * and gradient join the cost-to-go [S s; s' s_nn], [sl; sl_n] of z_{i+1}; at Nc that is
 * riccati_tail's M. Through Phi it is stage_back's [xx xu; xu' uu]; a free move minimises
 * over the fifth entry, which leaves xx - xu xu'/uu and no dependence on the previous
 * torque. 0 if not positive. */
static int move_newton(Problem *p, const double *grad, const double *wt, double *dir) {
  enum { NZ = NX + 1 };
  double S[NZ * NZ], sl[NZ] = {0.0, 0.0, 0.0, 0.0, 0.0};
  memcpy(S, p->M, sizeof(S));
  for (int i = p->Nc - 1; i >= 0; --i) {
    const double *A = p->As + NX * NX * i, *B = p->Bs + NX * i;
    S[NX + NZ * NX] += p->R + wt[i];
    sl[NX] += grad[i];
    double xx[NX * NX], xu[NX], lx[NX];
    const double uu = stage_back(S, NZ, S + NZ * NX, S[NX + NZ * NX], A, B, p->QX + NX * i,
                                 stage_hessian(p, i),
                                 xx, xu);
    /* The linear term through Phi: [A' sl_x; B' sl_x + sl_n]. */
    double ln = sl[NX];
    for (int c = 0; c < NX; ++c) {
      double acc = 0.0;
      for (int k = 0; k < NX; ++k) acc += A[k + NX * c] * sl[k];
      lx[c] = acc;
      ln += B[c] * sl[c];
    }
    double *K = p->K5 + NZ * i;
    if (p->free_mask[i]) {
      if (!(uu > 0.0)) return 0;
      const double kff = -ln / uu;
      p->kff[i] = kff;
      for (int r = 0; r < NX; ++r) {
        K[r] = -xu[r] / uu;
        lx[r] += xu[r] * kff;
        for (int c = 0; c < NX; ++c) xx[r + NX * c] -= xu[r] * xu[c] / uu;
      }
      K[NX] = -1.0;
      for (int c = 0; c < NX; ++c) {
        for (int r = 0; r < NX; ++r) S[r + NZ * c] = xx[r + NX * c];
        S[NX + NZ * c] = S[c + NZ * NX] = 0.0;
      }
      S[NX + NZ * NX] = 0.0;
      memcpy(sl, lx, sizeof(lx));
      sl[NX] = 0.0;
    } else {
      p->kff[i] = 0.0;
      memset(K, 0, sizeof(double) * NZ);
      for (int c = 0; c < NX; ++c) {
        for (int r = 0; r < NX; ++r) S[r + NZ * c] = xx[r + NX * c];
        S[NX + NZ * c] = S[c + NZ * NX] = xu[c];
      }
      S[NX + NZ * NX] = uu;
      memcpy(sl, lx, sizeof(lx));
      sl[NX] = ln;
    }
  }
  double z[NZ] = {0.0, 0.0, 0.0, 0.0, 0.0};
  for (int i = 0; i < p->Nc; ++i) {
    const double *A = p->As + NX * NX * i, *B = p->Bs + NX * i, *K = p->K5 + NZ * i;
    double m = p->kff[i];
    for (int r = 0; r < NZ; ++r) m += K[r] * z[r];
    dir[i] = m;
    const double torque = z[NX] + m;
    linear_step(A, B, z, torque, z);
    z[NX] = torque;
  }
  return 1;
}

/* The augmented Lagrangian term of |U_k + d_k| <= N_max (multipliers lam_hi, lam_lo >= 0,
 * weight rho) at the deviation d_k; with slope non-NULL also its derivative and curvature. */
static double bound_term(const Problem *p, int k, double U, double d, double rho,
                         double *slope, double *curvature) {
  const double above = U + d - p->N_max + p->lam_hi[k] / rho;
  const double below = -p->N_max - U - d + p->lam_lo[k] / rho;
  double value = 0.0, s = 0.0, c = 0.0;
  if (above > 0.0) { value += 0.5 * rho * above * above; s += rho * above; c += rho; }
  if (below > 0.0) { value += 0.5 * rho * below * below; s -= rho * below; c += rho; }
  if (slope) *slope = s, *curvature = c;
  return value;
}

/* min 0.5 d'Hd + g'd over d = L m, the moves within [lo, hi] (lo <= 0 <= hi) and |U + d| <=
 * N_max: the bound by an augmented Lagrangian (Hestenes-Powell; the multipliers updated until
 * it holds to 1e-9 (1 + N_max)), each inner problem, piecewise quadratic in the moves within a
 * box, by projected (semismooth) Newton steps as box_qp's. d out. 1 when solved. */
static int move_qp(Problem *p, const double *g, const double *U, const double *lo,
                   const double *hi, double *d) {
  const int n = p->Nc;
  double *m = p->mv, *G = p->grad, *gm = p->step, *mt = p->mt, *dt = p->trial, *Hd = p->hd;
  /* rho: a multiple (weight, kept in the work array from step to step) of the larger
   * curvature of the first torque and of the held last one (the largest stage effects).
   * Larger needs fewer multiplier updates but more Newton steps across the penalty's kinks;
   * so the multiple grows tenfold when the bound's violation falls slowly, and shrinks
   * tenfold when the Newton steps stall. */
  memset(dt, 0, sizeof(double) * n);
  dt[0] = 1.0;
  double curvature = riccati_quad(p, dt);
  dt[0] = 0.0, dt[n - 1] = 1.0;
  curvature = fmax(curvature, riccati_quad(p, dt));
  if (!(curvature > 0.0)) curvature = 1.0;
  double *weight = p->rho_weight, last_violation = INFINITY;
  if (!(*weight >= 1.0 && *weight <= 1e6)) *weight = 1e3;
  double rho = *weight * curvature;
  double gmax = 0.0;
  for (int k = 0; k < n; ++k) gmax = fmax(gmax, fabs(g[k]));
  const double eps = 1e-9 * p->move;
  memset(m, 0, sizeof(double) * n);
  for (int outer = 0; outer < 50; ++outer) {
    int solved = 0;
    for (int it = 0; it < 100; ++it) {
      p->qp_iterations++;
      prefix_sums(m, d, n);
      if (it > 0 || outer > 0) riccati_product(p, d, Hd);
      else memset(Hd, 0, sizeof(double) * n);  /* m = 0 */
      for (int k = 0; k < n; ++k) {
        double slope, curvature;
        Hd[k] += g[k];  /* now the quadratic part's gradient */
        bound_term(p, k, U[k], d[k], rho, &slope, &curvature);
        G[k] = Hd[k] + slope;
        p->wt[k] = curvature;
      }
      suffix_sums(G, gm, n);
      double pg = 0.0, scale = 0.0;
      for (int j = 0; j < n; ++j) {
        scale = fmax(scale, fabs(gm[j]));
        /* Within eps of a bound is at it (an epsilon-active set, as Bertsekas's): a move
         * that ends a rounding error short of its bound would be free, and its Newton
         * step, clipped at once, would leave no descent along the projection. */
        p->free_mask[j] = !binding(m[j], lo[j] + eps, hi[j] - eps, gm[j]);
        if (p->free_mask[j]) pg = fmax(pg, fabs(gm[j]));
      }
      const double tolerance = 1e-10 * (1.0 + gmax + scale);
      if (pg <= tolerance) { solved = 1; break; }
      if (!move_newton(p, G, p->wt, p->dir)) return 0;
      /* Along the projection, the change of the Lagrangian summed from its parts (the
       * values themselves are too large to compare at the last digits); the quadratic part
       * from the direction's own where no move is clipped, without a pass over the stages. */
      prefix_sums(p->dir, dt, n);
      const double direction_quad = riccati_quad(p, dt);
      double alpha = 1.0;
      for (;;) {
        double lin = 0.0;
        int clipped = 0;
        for (int j = 0; j < n; ++j) {
          const double t = m[j] + alpha * p->dir[j];
          mt[j] = t < lo[j] ? lo[j] : (t > hi[j] ? hi[j] : t);
          clipped |= mt[j] != t;
          dt[j] = mt[j] - m[j];
          lin += gm[j] * dt[j];
        }
        prefix_sums(dt, p->dd, n);
        double change = 0.5 * (clipped ? riccati_quad(p, p->dd)
                                       : alpha * alpha * direction_quad);
        for (int k = 0; k < n; ++k)
          change += Hd[k] * p->dd[k]
                    + bound_term(p, k, U[k], d[k] + p->dd[k], rho, NULL, NULL)
                    - bound_term(p, k, U[k], d[k], rho, NULL, NULL);
        if (change <= 1e-4 * lin) break;
        alpha *= 0.5;
        if (alpha < 1e-12) break;
      }
      /* No decrease left above rounding: solved if near enough (the Lagrangian's
       * curvature, up to rho, limits the digits of its gradient). */
      if (alpha < 1e-12) { solved = pg <= 1e3 * tolerance; break; }
      memcpy(m, mt, sizeof(double) * n);
    }
    if (!solved) {
      if (*weight <= 1.0) return 0;
      *weight *= 0.1, rho *= 0.1;
      continue;
    }
    prefix_sums(m, d, n);
    double violation = 0.0;
    for (int k = 0; k < n; ++k) {
      violation = fmax(violation, fabs(U[k] + d[k]) - p->N_max);
      p->lam_hi[k] = fmax(0.0, p->lam_hi[k] + rho * (U[k] + d[k] - p->N_max));
      p->lam_lo[k] = fmax(0.0, p->lam_lo[k] + rho * (-p->N_max - U[k] - d[k]));
    }
    if (violation <= 1e-9 * (1.0 + p->N_max)) return 1;
    /* A slow decrease: the weight is small against some torque's curvature. */
    if (violation > 0.25 * last_violation && *weight < 1e6) *weight *= 10.0, rho *= 10.0;
    last_violation = violation;
  }
  return 0;
}

/* The bounds of the move deviations at U (rate limit), and U made feasible first: each torque
 * clamped into the move from its predecessor (the last command for the first) and the torque
 * bound, which keeps both (the two intervals overlap). */
static void move_bounds(const Problem *p, double *U, double *lo, double *hi) {
  const int known = !isnan(p->prev);
  double before = p->prev;
  for (int k = 0; k < p->Nc; ++k) {
    double u = U[k];
    if (k > 0 || known) u = fmin(fmax(u, before - p->move), before + p->move);
    U[k] = u = fmin(fmax(u, -p->N_max), p->N_max);
    if (k == 0 && !known) {
      lo[k] = -1e300, hi[k] = 1e300;
    } else {
      /* A move at its limit to rounding is at it: a bound 1e-16 away from the start would
       * leave the move free, its Newton step clipped at once, and the projected step no
       * descent direction. */
      const double slack = 1e-9 * p->move;
      lo[k] = -p->move - (u - before);
      hi[k] = p->move - (u - before);
      lo[k] = lo[k] > -slack ? 0.0 : lo[k];
      hi[k] = hi[k] < slack ? 0.0 : hi[k];
    }
    before = u;
  }
}

/* The QP step at U: the box QP, or under the rate limit the moves' (U made feasible). */
static int qp_step(Problem *p, double *U, double *lo, double *hi) {
  const int Nc = p->Nc;
  if (p->move > 0.0) {
    move_bounds(p, U, lo, hi);
    return move_qp(p, p->g, U, lo, hi, p->d);
  }
  for (int i = 0; i < Nc; ++i) { lo[i] = -p->N_max - U[i]; hi[i] = p->N_max - U[i]; }
  return box_qp(p, p->g, lo, hi, p->d);
}

/* Projected-gradient residual of the bound-constrained problem at U: the KKT residual. */
static double kkt_residual(const Problem *p, const double *U, const double *g) {
  double res = 0.0;
  for (int i = 0; i < p->Nc; ++i)
    if (!binding(U[i], -p->N_max, p->N_max, g[i])) res = fmax(res, fabs(g[i]));
  return res;
}

/* Whether the QP's Hessian (riccati_tail run) is positive definite over all the torques: the
 * Riccati recursion with every torque free, its pivots the factor's (the direction unused). */
static int positive_definite(Problem *p) {
  for (int i = 0; i < p->Nc; ++i) p->free_mask[i] = 1;
  return riccati_newton(p, p->g, p->dir);
}

/* Real-time iteration: one Gauss-Newton step from U, taken whole, its prediction and cost by
 * the stage map; no convergence test (acados' SQP_RTI). */
static int rti_step(Problem *p, double *U, double *cost, int *iterations, double *kkt) {
  const int Nc = p->Nc;
  double lo[Nc], hi[Nc];
  *iterations = 1;
  for (int i = 0; i < Nc; ++i) U[i] = fmin(fmax(U[i], -p->N_max), p->N_max);
  if (p->move > 0.0) move_bounds(p, U, lo, hi);
  int status = evaluate(p, U, cost, p->g, p->X);
  if (status) return status;
  *kkt = kkt_residual(p, U, p->g);
  riccati_tail(p);
  if (!qp_step(p, U, lo, hi)) return QP_FAILED;
  for (int i = 0; i < Nc; ++i) U[i] = fmin(fmax(U[i] + p->d[i], -p->N_max), p->N_max);
  return evaluate_at(p, U, cost, p->gt, p->X, 0);
}

/* Whether the point after a step of largest torque dmax is converged, the step before it
 * having been previous (INFINITY: none yet): the steps contract by theta = dmax / previous,
 * so the new point's distance to the solution is about theta / (1 - theta) dmax, asked to
 * be below step_tol, the distance the step test accepts. The simplified Newton stopping
 * rule of Hairer and Wanner (Solving Ordinary Differential Equations II, 2nd ed., 1996,
 * IV.8, RADAU5). Gauss-Newton contracts here by 0.004-0.04 a step: without it, a vertical
 * solve whose second step was 3.8e-5 N m evaluated the Jacobians at the next point and took
 * a third QP only to find a step of 7e-7. */
static int converged_after(const Problem *p, double dmax, double previous) {
  if (!(previous < INFINITY)) return 0;  /* a first step: no contraction measured */
  const double theta = dmax / previous;
  return theta < 1.0 && theta / (1.0 - theta) * dmax < p->step_tol;
}

/* Gauss-Newton SQP from U (clipped into the bounds); U, X, cost and counters out. */
static int solve(Problem *p, double *U, double *cost, int *iterations, double *kkt) {
  const int Nc = p->Nc;
  double lo[Nc], hi[Nc];
  const int rated = p->move > 0.0;
  for (int i = 0; i < Nc; ++i) U[i] = fmin(fmax(U[i], -p->N_max), p->N_max);
  if (rated) move_bounds(p, U, lo, hi);
  int status = evaluate(p, U, cost, p->g, p->X);
  if (status) { *iterations = 0; return status; }
  double previous = INFINITY;  /* the last QP step's largest torque, N m */
  for (int it = 1; it <= p->max_iter; ++it) {
    *iterations = it;
    /* Converged: stationary within the bounds (the KKT conditions of the NLP: J'r is its
     * exact gradient) to a tolerance relative to the cost. Under the rate limit the QP step
     * below measures that (the moves' multipliers are the QP's). */
    *kkt = rated ? INFINITY : kkt_residual(p, U, p->g);
    if (*kkt <= p->kkt_tol * (1.0 + *cost)) return OK;
    if (p->budget > 0.0 && now() - p->start > p->budget) return BUDGET;
    /* From exact_from on, the exact Hessian (the dynamics' second derivatives weighted by
     * the adjoints): where a residual is large (a soft bound far beyond reach), Gauss-Newton
     * alone converges at a rate near 1. Not positive definite: Gauss-Newton for this one. */
    p->exact = p->exact_from > 0 && it >= p->exact_from && stage_hessians(p, U) == OK;
    riccati_tail(p);  /* at U: the last point evaluated is the accepted one */
    if (p->exact && !positive_definite(p)) {
      p->exact = 0;
      riccati_tail(p);
    }
    if (!qp_step(p, U, lo, hi)) return QP_FAILED;
    double slope = 0.0, dmax = 0.0;
    for (int i = 0; i < Nc; ++i) { slope += p->g[i] * p->d[i]; dmax = fmax(dmax, fabs(p->d[i])); }
    if (rated) *kkt = dmax;
    /* No step left, or none that could lower the cost above rounding: stationary too. */
    if (dmax < p->step_tol || -slope < 1e-13 * (1.0 + *cost)) return OK;
    /* The point after this step converged: taken whole, its cost checked by the stage map
     * alone; refused by the line search, evaluated again in full as any trial. */
    int last = converged_after(p, dmax, previous);
    double alpha = 1.0, trial_cost = 0.0;
    double *Ut = p->gt + Nc;  /* scratch after gt */
    for (;;) {
      for (int i = 0; i < Nc; ++i)
        Ut[i] = fmin(fmax(U[i] + alpha * p->d[i], -p->N_max), p->N_max);
      status = evaluate_at(p, Ut, &trial_cost, p->gt, p->Xt, !last);
      if (status == OK && trial_cost <= *cost + 1e-4 * alpha * slope) break;
      if (last) {
        last = 0;
        continue;
      }
      /* The rate-limited QP is solved to its augmented Lagrangian's tolerance: a step of a
       * few micro-N m that no longer lowers the cost is that tolerance, not a failure. */
      if (alpha < 1e-6) return rated && dmax < 10.0 * p->step_tol ? OK : LINE_SEARCH_FAILED;
      alpha *= 0.5;
    }
    memcpy(U, Ut, sizeof(double) * Nc);
    *cost = trial_cost;
    memcpy(p->g, p->gt, sizeof(double) * Nc);
    memcpy(p->X, p->Xt, sizeof(double) * NX * (p->Np + 1));
    if (last) return OK;
    /* A contraction is measured between whole steps only: a damped one's size says nothing
     * of the next full step's. */
    previous = alpha == 1.0 ? dmax : INFINITY;
  }
  if (rated) return MAX_ITER;
  *kkt = kkt_residual(p, U, p->g);
  return *kkt <= p->kkt_tol * (1.0 + *cost) ? OK : MAX_ITER;
}

/* One control step.
 *   cfg: see the enum above; x0 (4), w (4), par (AUV_DOMP_NPAR: u in m/s first), N_max
 *   (N m); bounds: the soft state bounds [lo (4), hi (4)] (used with cfg[C_SOFT] > 0);
 *   rate: [largest move per period (N m, 0: no rate limit), the last command (N m, NAN:
 *     unknown)];
 *   targets: per-stage x_t (Np x 4, row per stage) and N_t (Np), or NULL for the
 *     offset-free steady state (cfg[C_OFFSET_FREE]) or zero;
 *   U (Nc): in, the previous solution when warm (shifted here); out, the solution;
 *   X ((Np + 1) x 4): out, predicted states; out: [cost, iterations, kkt, status,
 *   evaluations of the model over the horizon, QP iterations].
 * Returns the status (0: solved). */
int auv_domp_step(const double *cfg, const double *x0, const double *w, const double *par,
                  double N_max, const double *bounds, const double *rate,
                  const double *x_t, const double *N_t, double *U, int warm, double *X,
                  double *out, double *work) {
  Problem p;
  p.start = now();
  p.Np = (int) cfg[C_NP];
  p.Nc = (int) cfg[C_NC];
  p.max_iter = (int) cfg[C_MAX_ITER];
  p.rti = cfg[C_RTI] != 0.0;
  p.R = cfg[C_R];
  memcpy(p.Q, cfg + C_Q, sizeof(p.Q));
  memcpy(p.P, cfg + C_P, sizeof(p.P));
  p.kkt_tol = cfg[C_KKT_TOL];
  p.step_tol = cfg[C_STEP_TOL];
  p.budget = cfg[C_BUDGET];
  p.x0 = x0; p.w = w; p.N_max = N_max;
  memcpy(p.par, par, sizeof(p.par));
  p.soft = cfg[C_SOFT];
  p.exact_from = (int) cfg[C_EXACT_FROM];
  p.exact = 0;
  memcpy(p.lo, bounds, sizeof(p.lo));
  memcpy(p.hi, bounds + NX, sizeof(p.hi));
  p.move = rate[0] > 0.0 ? rate[0] : 0.0;
  p.prev = rate[1];
  p.evaluations = p.qp_iterations = 0;
  const int Np = p.Np, Nc = p.Nc;
  double *cursor = work;
  p.As = cursor; cursor += NX * NX * Np;
  p.Bs = cursor; cursor += NX * Np;
  p.DX = cursor; cursor += NX * Np;
  p.g = cursor; cursor += Nc;
  p.gt = cursor; cursor += 2 * Nc;  /* gt, then the line search's trial torques */
  p.d = cursor; cursor += Nc;
  p.grad = cursor; cursor += Nc;
  p.dir = cursor; cursor += Nc;
  p.trial = cursor; cursor += Nc;
  p.step = cursor; cursor += Nc;
  double *best_U = cursor; cursor += Nc;
  double *guess = cursor; cursor += Nc;
  p.X = X;
  p.Xt = cursor; cursor += NX * (Np + 1);
  double *targets_x = cursor; cursor += NX * Np;
  double *targets_N = cursor; cursor += Np;
  p.free_mask = (int *) cursor; cursor += Nc;
  p.K = cursor; cursor += NX * Nc;
  p.kff = cursor; cursor += Nc;
  p.DXQ = cursor; cursor += NX * (Np + 1);
  p.G = cursor; cursor += NX * Np;
  p.QX = cursor; cursor += NX * (Np + 1);
  p.mv = cursor; cursor += Nc;
  p.mt = cursor; cursor += Nc;
  p.lam_hi = cursor; cursor += Nc;
  p.lam_lo = cursor; cursor += Nc;
  p.wt = cursor; cursor += Nc;
  p.dd = cursor; cursor += Nc;
  p.hd = cursor; cursor += Nc;
  p.K5 = cursor; cursor += (NX + 1) * Nc;
  p.rho_weight = cursor; cursor += 1;
  p.LAM = cursor; cursor += NX * Np;
  p.HS = cursor; cursor += (NX + 1) * (NX + 1) * Np;
  for (int r = 0; r < NX; ++r) p.QX[r] = p.Q[r];  /* x_0: fixed, its weight never used */

  if (x_t == NULL) {
    double xs[NX] = {0.0, 0.0, 0.0, 0.0}, Ns = 0.0, ok = 0.0;
    if (cfg[C_OFFSET_FREE] != 0.0) {
      const double *arg[2] = {w, par};
      double *res[3] = {xs, &Ns, &ok};
      long long iw[AUV_DOMP_TARGET_IW + 1];
      double wk[AUV_DOMP_TARGET_WORK + 1];
      auv_domp_target(arg, res, iw, wk, 0);
      if (!(ok > 0.0)) { memset(xs, 0, sizeof(xs)); Ns = 0.0; }
    }
    for (int i = 0; i < Np; ++i) {
      memcpy(targets_x + NX * i, xs, sizeof(xs));
      targets_N[i] = Ns;
    }
    p.x_t = targets_x; p.N_t = targets_N;
  } else {
    p.x_t = x_t; p.N_t = N_t;
  }

  double cost = 0.0, kkt = 0.0, best_cost = INFINITY, best_kkt = 0.0;
  int iterations = 0, total = 0, status = MAX_ITER, best_status = -1;
  double best_X[NX * (Np + 1)];
  if (warm) {
    /* The previous inputs shifted by one period, the last one held. */
    memmove(U, U + 1, sizeof(double) * (Nc - 1));
    /* move_qp's multipliers of the torque bound, kept in the work array since the last
     * step, shifted the same way (the active bounds change little from step to step). */
    memmove(p.lam_hi, p.lam_hi + 1, sizeof(double) * (Nc - 1));
    memmove(p.lam_lo, p.lam_lo + 1, sizeof(double) * (Nc - 1));
    status = p.rti ? rti_step(&p, U, &cost, &iterations, &kkt)
                   : solve(&p, U, &cost, &iterations, &kkt);
    total = iterations;
    best_status = status; best_cost = cost; best_kkt = kkt;
    memcpy(best_U, U, sizeof(double) * Nc);
    memcpy(best_X, X, sizeof(best_X));
  }
  if (!warm || (best_status != OK && best_status != BUDGET && !p.rti)) {
    /* Cold start: zero and both saturations, the cheapest converged one kept (the problem
     * is not convex over long horizons); also where the warm start failed (a leg switch 50
     * m off the new leg, its last torque held for 90 stages), as the next step would. */
    const double starts[3] = {0.0, -N_max, N_max};
    for (int s = 0; s < 3; ++s) {
      for (int i = 0; i < Nc; ++i) guess[i] = starts[s];
      memset(p.lam_hi, 0, sizeof(double) * Nc);
      memset(p.lam_lo, 0, sizeof(double) * Nc);
      status = solve(&p, guess, &cost, &iterations, &kkt);
      total += iterations;
      const int better = best_status < 0 || (status == OK && best_status != OK) ||
                         ((status == OK) == (best_status == OK) && cost < best_cost);
      if (better) {
        best_status = status; best_cost = cost; best_kkt = kkt;
        memcpy(best_U, guess, sizeof(double) * Nc);
        memcpy(best_X, X, sizeof(best_X));
      }
      if (status == BUDGET) break;
    }
    memcpy(X, best_X, sizeof(best_X));
  }
  memcpy(U, best_U, sizeof(double) * Nc);
  out[0] = best_cost;
  out[1] = (double) total;
  out[2] = best_kkt;
  out[3] = (double) best_status;
  out[4] = (double) p.evaluations;
  out[5] = (double) p.qp_iterations;
  return best_status;
}

/* auv_domp_step with its buffers behind one table, for a caller that pays per argument
 * (ctypes: about 0.3 us each):
 *   b[0] cfg; b[1] io = [x0 (4), w (4), N_max, warm, stage targets given,
 *     par (AUV_DOMP_NPAR), soft bounds lo (4), hi (4), move, last command];
 *   b[2] x_t; b[3] N_t; b[4] U; b[5] X; b[6] out; b[7] work. */
int auv_domp_call(double *const *b) {
  const double *io = b[1];
  const int targets = io[10] != 0.0;
  return auv_domp_step(b[0], io, io + 4, io + 11, io[8], io + 11 + AUV_DOMP_NPAR,
                       io + 19 + AUV_DOMP_NPAR, targets ? b[2] : NULL, targets ? b[3] : NULL, b[4], (int) io[9], b[5],
                       b[6], b[7]);
}
