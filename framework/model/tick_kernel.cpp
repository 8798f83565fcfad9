/*
 * The compiled tick (tick_kernel.py): core/tick.py's tick for an observer x+ = M_o [x; y_prev; y; g u]
 * and the law u = g^-1 E (x_s - x*_s) of eq. (13), with g = M(y)^-1 by CRBA, as one call, bit for
 * bit the Python tick: the same CRBA
 * (Pinocchio's, LOCAL, as pin.crba), the same products and inverse (numpy's own OpenBLAS,
 * cblas_dgemv and dgesv, handed over as function pointers), the same element-wise steps.
 */
#include <pinocchio/multibody.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/serialization.hpp>

#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

namespace pin = pinocchio;

typedef void (*Gemv)(int order, int trans, int64_t m, int64_t n, double alpha, const double *a, int64_t lda,
                     const double *x, int64_t incx, double beta, double *y, int64_t incy);
typedef void (*Gesv)(const int64_t *n, const int64_t *nrhs, double *a, const int64_t *lda, int64_t *ipiv, double *b,
                     const int64_t *ldb, int64_t *info);

static const int ROW_MAJOR = 101, NO_TRANS = 111;

struct Kernel {
    pin::Model model;
    pin::Data data;
    int n, s, W, m;
    std::vector<int64_t> sym, to_pin;        /* declared M(i, j) = pin's row-major M[sym[i n + j]]; q_pin = y[to_pin] */
    std::vector<double> Mo, E, lower, upper, qp, diff, nu, A, B, flat;
    std::vector<int64_t> ipiv;
    double *w;                               /* the observer's own [x; y_prev; y; g u] */
    int off_yp, off_y, off_gu;
    Gemv gemv;
    Gesv gesv;

    Kernel(const pin::Model &mod, int n_, const int64_t *sym_, const int64_t *to_pin_, int s_, int W_, const double *Mo_,
           double *w_, int off_yp_, int off_y_, int off_gu_, int m_, const double *E_, const double *lo, const double *hi,
           Gemv gemv_, Gesv gesv_)
        : model(mod), data(mod), n(n_), s(s_), W(W_), m(m_), sym(sym_, sym_ + n_ * n_), to_pin(to_pin_, to_pin_ + n_),
          Mo(Mo_, Mo_ + s_ * W_), E(E_, E_ + m_ * 3 * n_), lower(lo, lo + m_), upper(hi, hi + m_), qp(n_),
          diff(3 * n_), nu(m_), A(n_ * n_), B(n_ * n_), flat(n_ * n_), ipiv(n_), w(w_), off_yp(off_yp_),
          off_y(off_y_), off_gu(off_gu_), gemv(gemv_), gesv(gesv_)
    {
    }

    /* One tick: x (s), and into g_inv = M (n x n), g = M^-1, u_cmd, u (m) and g u (n); false,
     * with nothing changed, if y is not finite (the Python tick predicts it from the estimate). */
    bool tick(const double *y, const double *ref, double *x, double *g, double *g_inv, double *u_cmd, double *u,
              double *gu)
    {
        for (int i = 0; i < n; i++)
            if (!std::isfinite(y[i]))
                return false;
        for (int i = 0; i < n; i++)
            w[off_y + i] = y[i];
        gemv(ROW_MAJOR, NO_TRANS, s, W, 1.0, Mo.data(), W, w, 1, 0.0, x, 1);          /* eq. (12), sampled */
        for (int i = 0; i < s; i++)
            w[i] = x[i];
        if (off_yp >= 0)
            for (int i = 0; i < n; i++)
                w[off_yp + i] = y[i];
        for (int i = 0; i < n; i++)
            qp[i] = y[to_pin[i]];
        pin::crba(model, data, Eigen::Map<const Eigen::VectorXd>(qp.data(), n), pin::Convention::LOCAL);
        for (int i = 0; i < n; i++)                                    /* pin.crba(...).ravel(): row-major */
            for (int j = 0; j < n; j++)
                flat[i * n + j] = data.M(i, j);
        for (int k = 0; k < n * n; k++)
            g_inv[k] = A[k] = flat[sym[k]];                           /* symmetric: its Fortran layout too */
        for (int k = 0; k < n * n; k++)
            B[k] = 0.0;
        for (int i = 0; i < n; i++)
            B[i * n + i] = 1.0;
        int64_t N = n, info = 0;
        gesv(&N, &N, A.data(), &N, ipiv.data(), B.data(), &N, &info);  /* numpy.linalg.inv's call */
        for (int i = 0; i < n; i++)
            for (int j = 0; j < n; j++)
                g[i * n + j] = B[j * n + i];
        for (int i = 0; i < 3 * n; i++)
            diff[i] = x[i] - ref[i];
        gemv(ROW_MAJOR, NO_TRANS, m, 3 * n, 1.0, E.data(), 3 * n, diff.data(), 1, 0.0, nu.data(), 1);
        gemv(ROW_MAJOR, NO_TRANS, m, m, 1.0, g_inv, m, nu.data(), 1, 0.0, u_cmd, 1);   /* eq. (13) */
        for (int i = 0; i < m; i++) {
            double v = std::isfinite(u_cmd[i]) ? u_cmd[i] : 0.0;
            v = v < lower[i] ? lower[i] : v;
            u[i] = v > upper[i] ? upper[i] : v;
        }
        gemv(ROW_MAJOR, NO_TRANS, n, m, 1.0, g, m, u, 1, 0.0, gu, 1);
        for (int i = 0; i < n; i++)
            w[off_gu + i] = gu[i];
        return true;
    }
};

extern "C" {
void *tk_new(const char *model_text, int n, const int64_t *sym, const int64_t *to_pin, int s, int W, const double *Mo,
             double *w, int off_yp, int off_y, int off_gu, int m, const double *E, const double *lo, const double *hi,
             void *gemv, void *gesv)
{
    try {
        pin::Model model;
        model.loadFromString(std::string(model_text));
        return new Kernel(model, n, sym, to_pin, s, W, Mo, w, off_yp, off_y, off_gu, m, E, lo, hi, (Gemv)gemv,
                          (Gesv)gesv);
    } catch (...) {
        return nullptr;
    }
}

void tk_free(void *k) { delete static_cast<Kernel *>(k); }

/* 0: ticked; 1: y is not finite, nothing done. */
int tk_tick(void *k, const double *y, const double *ref, double *x, double *g, double *g_inv, double *u_cmd, double *u,
            double *gu)
{
    return static_cast<Kernel *>(k)->tick(y, ref, x, g, g_inv, u_cmd, u, gu) ? 0 : 1;
}
}
