/*
 * [contact] step = "native": the compliant ground's RK4 step (CompliantContact in compliant.py,
 * Plant.step in plant.py) as one compiled call, on Pinocchio's C++ API: the same force law,
 * the same touchdown / lift-off / slip events frozen per step, the same stage arithmetic.
 * Each function below names its Python counterpart; keep the two equal (tests/test_contact.py).
 * Called through ctypes (compliant_native.py); the model arrives by Pinocchio's serialisation.
 * The plant's q, v and tau, the Python side's force and position arrays and the step's schedule
 * are set once, so a step is one call with no argument but the ground and its results are read
 * with no call at all.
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
    std::vector<int> has_anchor, watch, w_next;
    std::vector<double> ax, ay, z, dz;
    double *forces, *positions;                  /* (fx, fy, fn) and (x, y, z) per tip: the caller's arrays */
    double *q_io = nullptr, *v_io = nullptr;     /* the plant's state, integrated in place (ground_bind) */
    const double *tau_io = nullptr;
    double h_step = 0.0;                         /* the sub-step size and count of a step (ground_schedule) */
    int substeps = -1;
    double dt = std::numeric_limits<double>::infinity();
    bool has_tc0 = false;
    Vec tc0, tc, g, tau_held, tau_c, q2, v2, a1, a2, a3, a4;
    Jac J;

    Ground(const pin::Model &m, const int *f, int k, const double *law, double *forces_out, double *positions_out)
        : model(m), data(m), frames(f, f + k), h(law[0]), kn(law[1]), cn(law[2]), kt(law[3]), ct(law[4]),
          mu(law[5]), forces(forces_out), positions(positions_out), J(6, m.nv)
    {
        int n = m.nv;
        for (Vec *x : {&tc0, &tc, &g, &tau_held, &tau_c, &q2, &v2, &a1, &a2, &a3, &a4})
            x->setZero(n);
        w_next.reserve(k);
        watch.reserve(k);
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
        std::fill(forces, forces + 3 * k, 0.0);
        std::fill(positions, positions + 3 * k, std::numeric_limits<double>::quiet_NaN());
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
        g = J.row(0).transpose() * fx + J.row(1).transpose() * fy + J.row(2).transpose() * fn;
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

    /* CompliantContact.acceleration, into ``out`` */
    void acceleration(const Eigen::Ref<const Vec> &q, const Eigen::Ref<const Vec> &v, const Vec &tau, Vec &out)
    {
        if (watch.empty()) {
            out = aba(q, v, tau, nullptr);
            return;
        }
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
        out = aba(q, v, tau, any ? &tc : nullptr);
    }

    /* CompliantContact.end_step */
    void end_step(const Eigen::Ref<const Vec> &q, const Eigen::Ref<const Vec> &v)
    {
        std::fill(forces, forces + 3 * frames.size(), 0.0);
        w_next.clear();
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
        watch.swap(w_next);
    }

    /* Plant.step with begin_step / first_acceleration inlined: nsub RK4 sub-steps of size hs
     * with the bound tau held, as the row combinations of Plant._butcher; false if v is not finite. */
    bool step(double hs, int nsub)
    {
        int n = model.nv;
        Eigen::Map<Vec> q(q_io, n), v(v_io, n);
        tau_held = Eigen::Map<const Vec>(tau_io, n);
        const Vec &tau = tau_held;
        double hh = 0.5 * hs, h2 = hs * hs;
        for (int s = 0; s < nsub; s++) {
            if (hs != dt) {          /* begin_step */
                dt = hs;
                update_watch();
            }
            a1 = aba(q, v, tau, has_tc0 ? &tc0 : nullptr);   /* first_acceleration */
            q2 = q + hh * v;
            v2 = v + hh * a1;
            acceleration(q2, v2, tau, a2);
            q2 = q + hh * v + (h2 / 4) * a1;
            v2 = v + hh * a2;
            acceleration(q2, v2, tau, a3);
            q2 = q + hs * v + (h2 / 2) * a2;
            v2 = v + hs * a3;
            acceleration(q2, v2, tau, a4);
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
/* forces_out, positions_out: 3 k doubles each, kept current from now on (the Python side's arrays). */
void *ground_new(const char *model_text, const int *frames, int k, const double *law, double *forces_out,
                 double *positions_out)
{
    try {
        pin::Model m;
        m.loadFromString(std::string(model_text));
        return new Ground(m, frames, k, law, forces_out, positions_out);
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

/* The plant's q and v (integrated in place by ground_step) and tau (held over a step). */
void ground_bind(void *g, double *q, double *v, const double *tau)
{
    Ground &G = *static_cast<Ground *>(g);
    G.q_io = q;
    G.v_io = v;
    G.tau_io = tau;
}

/* Each step from now on: nsub RK4 sub-steps of h. */
void ground_schedule(void *g, double h, int nsub)
{
    Ground &G = *static_cast<Ground *>(g);
    G.h_step = h;
    G.substeps = nsub;
}

/* 1: stepped; 0: v is not finite; -1: nothing bound to step, or no schedule. */
int ground_step(void *g)
{
    Ground &G = *static_cast<Ground *>(g);
    if (!G.q_io || G.substeps < 0)
        return -1;
    return G.step(G.h_step, G.substeps) ? 1 : 0;
}

/* World heights of points fixed to joints at the end of the last step (FallWatch.points_z): point i
 * is offsets[3i..3i+2] in the frame of joint joints[i], placed as Pinocchio places a frame there. */
void ground_heights(void *g, const int *joints, const double *offsets, int count, double *out)
{
    Ground &G = *static_cast<Ground *>(g);
    for (int i = 0; i < count; i++) {
        const pin::SE3 point(pin::SE3::Matrix3::Identity(), Eigen::Map<const Eigen::Vector3d>(offsets + 3 * i));
        out[i] = (G.data.oMi[joints[i]] * point).translation()[2];
    }
}

/* Anchors as (has, x, y) per tip. */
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
