/*
 * [contact] step = "native": the compliant ground's RK4 step (CompliantContact in compliant.py,
 * Plant.step in plant.py) as one compiled call, on Pinocchio's C++ API: the same force law,
 * the same touchdown / lift-off / slip events frozen per step, the same stage arithmetic.
 * Each function below names its Python counterpart; keep the two equal (tests/test_contact.py).
 * Called through ctypes (compliant_native.py); the model arrives by Pinocchio's serialisation.
 */
#include <pinocchio/multibody.hpp>
#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/serialization.hpp>

#include <cmath>
#include <limits>
#include <string>
#include <vector>

namespace pin = pinocchio;
using Vec = Eigen::VectorXd;
using Jac = Eigen::Matrix<double, 6, Eigen::Dynamic>;

static const double WATCH_MARGIN = 2e-3, A_MAX = 1000.0;

struct Ground {
    pin::Model model;
    pin::Data data;
    std::vector<pin::FrameIndex> frames;
    double h, kn, cn, kt, ct, mu;
    std::vector<int> has_anchor, watch;
    std::vector<double> ax, ay, z, dz, forces, positions;
    double dt = std::numeric_limits<double>::infinity();
    bool has_tc0 = false;
    Vec tc0, tc, tau_c, q2, v2, a1, a2, a3, a4;
    Jac J;

    Ground(const pin::Model &m, const int *f, int k, const double *law)
        : model(m), data(m), frames(f, f + k), h(law[0]), kn(law[1]), cn(law[2]), kt(law[3]), ct(law[4]),
          mu(law[5]), J(6, m.nv)
    {
        int n = m.nv;
        for (Vec *x : {&tc0, &tc, &tau_c, &q2, &v2, &a1, &a2, &a3, &a4})
            x->setZero(n);
        clear();
    }

    void clear()   /* CompliantContact._clear */
    {
        size_t k = frames.size();
        has_anchor.assign(k, 0);
        ax.assign(k, 0.0);
        ay.assign(k, 0.0);
        z.assign(k, std::numeric_limits<double>::infinity());
        dz.assign(k, 0.0);
        forces.assign(3 * k, 0.0);
        positions.assign(3 * k, std::numeric_limits<double>::quiet_NaN());
        watch.clear();
        for (size_t i = 0; i < k; i++)
            watch.push_back((int)i);
        dt = std::numeric_limits<double>::infinity();
        has_tc0 = false;
    }

    double reach() const { return WATCH_MARGIN + 0.5 * A_MAX * dt * dt; }

    void update_watch()   /* CompliantContact._update_watch */
    {
        double r = reach();
        watch.clear();
        for (size_t i = 0; i < frames.size(); i++)
            if (has_anchor[i] || z[i] - h < r + 2.0 * std::fabs(dz[i]))
                watch.push_back((int)i);
    }

    /* The tangential force (fx, fy) scaled back onto the friction cone |F_t| <= mu fn. */
    void on_cone(double fn, double &fx, double &fy) const
    {
        double lim = mu * fn, ft2 = fx * fx + fy * fy;
        if (ft2 > lim * lim) {
            double s = lim / std::sqrt(ft2);
            fx *= s;
            fy *= s;
        }
    }

    /* J^T F of one tip into tc (a force at the tip, no moment: only J's linear rows). */
    void add_force(double fx, double fy, double fn, bool &any)
    {
        Vec g = J.row(0).transpose() * fx + J.row(1).transpose() * fy + J.row(2).transpose() * fn;
        if (any)
            tc += g;
        else
            tc = g, any = true;
    }

    /* q'' by ABA under tau plus the contact forces' J^T F, if any (nullptr: none). */
    const Vec &aba(const Eigen::Ref<const Vec> &q, const Eigen::Ref<const Vec> &v, const Vec &tau, const Vec *contact)
    {
        if (contact) {
            tau_c = tau + *contact;
            return pin::aba(model, data, q, v, tau_c, pin::Convention::WORLD);
        }
        return pin::aba(model, data, q, v, tau, pin::Convention::WORLD);
    }

    /* CompliantContact.acceleration */
    Vec acceleration(const Eigen::Ref<const Vec> &q, const Eigen::Ref<const Vec> &v, const Vec &tau)
    {
        if (watch.empty())
            return aba(q, v, tau, nullptr);
        pin::computeJointJacobians(model, data, q);
        bool any = false;
        for (int i : watch) {
            const Eigen::Vector3d p = pin::updateFramePlacement(model, data, frames[i]).translation();
            double pen = h - p[2];
            if (pen <= 0.0)
                continue;
            J.setZero();
            pin::getFrameJacobian(model, data, frames[i], pin::LOCAL_WORLD_ALIGNED, J);
            Eigen::Vector3d w = J.topRows<3>() * v;
            double fn = kn * pen - cn * w[2];
            if (fn <= 0.0)
                continue;
            double fx, fy;
            if (!has_anchor[i]) {
                fx = -ct * w[0];
                fy = -ct * w[1];
            } else {
                fx = -kt * (p[0] - ax[i]) - ct * w[0];
                fy = -kt * (p[1] - ay[i]) - ct * w[1];
            }
            on_cone(fn, fx, fy);
            add_force(fx, fy, fn, any);
        }
        return aba(q, v, tau, any ? &tc : nullptr);
    }

    /* CompliantContact.end_step */
    void end_step(const Eigen::Ref<const Vec> &q, const Eigen::Ref<const Vec> &v)
    {
        std::fill(forces.begin(), forces.end(), 0.0);
        std::vector<int> w_next;
        double r = reach();
        bool any = false;
        pin::computeJointJacobians(model, data, q);
        for (size_t i = 0; i < frames.size(); i++) {
            const Eigen::Vector3d p = pin::updateFramePlacement(model, data, frames[i]).translation();
            positions[3 * i] = p[0];
            positions[3 * i + 1] = p[1];
            positions[3 * i + 2] = p[2];
            double zi = p[2];
            double dzi = std::isinf(z[i]) ? 0.0 : zi - z[i];
            dz[i] = dzi;
            z[i] = zi;
            double pen = h - zi;
            bool near = zi - h < r + 2.0 * std::fabs(dzi);
            if (pen <= 0.0) {
                has_anchor[i] = 0;
                if (near)
                    w_next.push_back((int)i);
                continue;
            }
            J.setZero();
            pin::getFrameJacobian(model, data, frames[i], pin::LOCAL_WORLD_ALIGNED, J);
            Eigen::Vector3d w = J.topRows<3>() * v;
            double fn = kn * pen - cn * w[2];
            if (fn <= 0.0) {
                has_anchor[i] = 0;
                if (near)
                    w_next.push_back((int)i);
                continue;
            }
            w_next.push_back((int)i);
            if (!has_anchor[i]) {
                has_anchor[i] = 1;
                ax[i] = p[0];
                ay[i] = p[1];
            }
            double dx = p[0] - ax[i], dy = p[1] - ay[i];
            double stretch = std::hypot(dx, dy);
            if (kt > 0.0 && stretch * kt > mu * fn) {
                double s = mu * fn / (kt * stretch);
                dx *= s;
                dy *= s;
                ax[i] = p[0] - dx;
                ay[i] = p[1] - dy;
            }
            double fx = -kt * dx - ct * w[0], fy = -kt * dy - ct * w[1];
            on_cone(fn, fx, fy);
            add_force(fx, fy, fn, any);
            forces[3 * i] = fx;
            forces[3 * i + 1] = fy;
            forces[3 * i + 2] = fn;
        }
        has_tc0 = any;
        if (any)
            tc0 = tc;
        watch = w_next;
    }

    /* Plant.step with begin_step / first_acceleration inlined: nsub RK4 sub-steps of size hs
     * with tau held, as the row combinations of Plant._butcher; false if v is not finite. */
    bool step(double *qp, double *vp, const double *taup, double hs, int nsub)
    {
        int n = model.nv;
        Eigen::Map<Vec> q(qp, n), v(vp, n);
        const Vec tau = Eigen::Map<const Vec>(taup, n);
        double hh = 0.5 * hs, h2 = hs * hs;
        for (int s = 0; s < nsub; s++) {
            if (hs != dt) {          /* begin_step */
                dt = hs;
                update_watch();
            }
            a1 = aba(q, v, tau, has_tc0 ? &tc0 : nullptr);   /* first_acceleration */
            q2 = q + hh * v;
            v2 = v + hh * a1;
            a2 = acceleration(q2, v2, tau);
            q2 = q + hh * v + (h2 / 4) * a1;
            v2 = v + hh * a2;
            a3 = acceleration(q2, v2, tau);
            q2 = q + hs * v + (h2 / 2) * a2;
            v2 = v + hs * a3;
            a4 = acceleration(q2, v2, tau);
            q2 = q + hs * v + (h2 / 6) * a1 + (h2 / 6) * a2 + (h2 / 6) * a3;
            v2 = v + (hs / 6) * a1 + (hs / 3) * a2 + (hs / 3) * a3 + (hs / 6) * a4;
            q = q2;
            v = v2;
            end_step(q, v);
        }
        return std::isfinite(v.dot(v));
    }
};

extern "C" {
void *ground_new(const char *model_text, const int *frames, int k, const double *law)
{
    try {
        pin::Model m;
        m.loadFromString(std::string(model_text));
        return new Ground(m, frames, k, law);
    } catch (...) {
        return nullptr;
    }
}

void ground_free(void *g) { delete static_cast<Ground *>(g); }

/* CompliantContact.reset after check_start: forget every event, then one end-of-step pass. */
void ground_reset(void *g, const double *q, const double *v)
{
    Ground &G = *static_cast<Ground *>(g);
    int n = G.model.nv;
    G.clear();
    G.end_step(Eigen::Map<const Vec>(q, n), Eigen::Map<const Vec>(v, n));
}

int ground_step(void *g, double *q, double *v, const double *tau, double h, int nsub)
{
    return static_cast<Ground *>(g)->step(q, v, tau, h, nsub) ? 1 : 0;
}

/* (fx, fy, fn) per tip at the end of the last step; anchors as (has, x, y) per tip. */
void ground_forces(void *g, double *out)
{
    Ground &G = *static_cast<Ground *>(g);
    std::copy(G.forces.begin(), G.forces.end(), out);
}

/* World positions (x, y, z) per tip at the end of the last step. */
void ground_positions(void *g, double *out)
{
    Ground &G = *static_cast<Ground *>(g);
    std::copy(G.positions.begin(), G.positions.end(), out);
}

void ground_anchors(void *g, double *out)
{
    Ground &G = *static_cast<Ground *>(g);
    for (size_t i = 0; i < G.frames.size(); i++) {
        out[3 * i] = G.has_anchor[i];
        out[3 * i + 1] = G.ax[i];
        out[3 * i + 2] = G.ay[i];
    }
}
}
