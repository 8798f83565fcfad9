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
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/serialization.hpp>

#include <cmath>
#include <limits>
#include <string>
#include <vector>

namespace pin = pinocchio;
using Vec = Eigen::VectorXd;
using Jac = Eigen::Matrix<double, 6, Eigen::Dynamic>;

/* Pinocchio's AbaWorldConventionForwardStep2 (aba.hxx) without its last two lines, the bodies'
 * accelerations and forces it stores as a by-product: q'' alone, in the same operations. */
struct AbaAccelerationStep : public pin::fusion::JointUnaryVisitorBase<AbaAccelerationStep> {
    typedef boost::fusion::vector<const pin::Model &, pin::Data &> ArgsType;

    template <typename JointModel>
    static void algo(const pin::JointModelBase<JointModel> &jmodel,
                     pin::JointDataBase<typename JointModel::JointDataDerived> &jdata, const pin::Model &model,
                     pin::Data &data)
    {
        typedef typename pin::SizeDepType<JointModel::NV>::template ColsReturn<pin::Data::Matrix6x>::Type ColBlock;
        ColBlock J_cols = jmodel.jointCols(data.J);
        const pin::JointIndex i = jmodel.id();
        data.oa_gf[i] += data.oa_gf[model.parents[i]];
        jmodel.jointVelocitySelector(data.ddq).noalias() =
            jdata.Dinv() * jmodel.jointVelocitySelector(data.u) - jdata.UDinv().transpose() * data.oa_gf[i].toVector();
        data.oa_gf[i].toVector().noalias() += J_cols * jmodel.jointVelocitySelector(data.ddq);
    }
};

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
    bool forward_at_end = false;                 /* data holds end_step's forward pass at (q_end, v_end) */
    Vec tc0, tc, g, tau_held, q2, v2, a1, a2, a3, a4, q_end, v_end;
    Jac J;

    Ground(const pin::Model &m, const int *f, int k, const double *law, double *forces_out, double *positions_out)
        : model(m), data(m), frames(f, f + k), h(law[0]), kn(law[1]), cn(law[2]), kt(law[3]), ct(law[4]),
          mu(law[5]), forces(forces_out), positions(positions_out), J(6, m.nv)
    {
        int n = m.nv;
        for (Vec *x : {&tc0, &tc, &g, &tau_held, &q2, &v2, &a1, &a2, &a3, &a4, &q_end, &v_end})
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

    /* Pinocchio's WORLD-convention ABA (abaWorldConvention, aba.hxx) in its two halves. Its
     * forward pass places the joints and writes their world Jacobian columns as
     * computeJointJacobians does, and the torque enters only its backward pass: so a stage's tip
     * forces are found between the two from the forward pass's own kinematics, the same
     * operations and bits as a kinematics pass before a whole ABA call, at one pass less. */
    template <typename Q, typename V>
    void aba_forward(const Q &q, const V &v)
    {
        typedef pin::impl::AbaWorldConventionForwardStep1<double, 0, pin::JointCollectionDefaultTpl, Q, V> Pass1;
        data.oa_gf[0] = -model.gravity;
        data.of[0].setZero();
        for (pin::JointIndex i = 1; i < (pin::JointIndex)model.njoints; ++i)
            Pass1::run(model.joints[i], data.joints[i], typename Pass1::ArgsType(model, data, q, v));
    }

    /* q'' under tau plus the contact forces' J^T F, if any (nullptr: none), after aba_forward. */
    const Vec &aba_backward(const Vec &tau, const Vec *contact)
    {
        typedef pin::impl::AbaWorldConventionBackwardStep<double, 0, pin::JointCollectionDefaultTpl> Pass2;
        typedef AbaAccelerationStep Pass3;
        if (contact)
            data.u = tau + *contact;
        else
            data.u = tau;
        forward_at_end = false;
        const pin::JointIndex last = (pin::JointIndex)model.njoints - 1;
        for (pin::JointIndex i = last; i > 0; --i)
            Pass2::run(model.joints[i], data.joints[i], typename Pass2::ArgsType(model, data));
        for (pin::JointIndex i = 1; i <= last; ++i)
            Pass3::run(model.joints[i], data.joints[i], typename Pass3::ArgsType(model, data));
        return data.ddq;
    }

    /* Tip i's world position from the joint placements in data: the translation of
     * updateFramePlacement's oMi * placement, the same expression, without the rotation. */
    Eigen::Vector3d tip_position(int i) const
    {
        const pin::Frame &f = model.frames[frames[i]];
        const pin::SE3 &oMi = data.oMi[f.parentJoint];
        return oMi.translation() + oMi.rotation() * f.placement.translation();
    }

    /* Tip i's world velocity: the linear rows of its LOCAL_WORLD_ALIGNED Jacobian (left in J) times
     * v. getFrameJacobian's own steps from the Jacobian columns in data: that frame's Jacobian
     * depends on its placement through the position p alone. */
    Eigen::Vector3d tip_velocity(int i, const Eigen::Vector3d &p, const Eigen::Ref<const Vec> &v)
    {
        J.setZero();
        pin::details::translateJointJacobian(model, data, model.frames[frames[i]].parentJoint, pin::LOCAL_WORLD_ALIGNED,
                                             pin::SE3(pin::SE3::Matrix3::Identity(), p), data.J, J);
        return J.topRows<3>() * v;
    }

    /* CompliantContact.acceleration, into ``out`` */
    void acceleration(const Eigen::Ref<const Vec> &q, const Eigen::Ref<const Vec> &v, const Vec &tau, Vec &out)
    {
        aba_forward(q, v);
        bool any = false;
        for (int i : watch) {
            const Eigen::Vector3d p = tip_position(i);
            double pen = h - p[2];
            if (pen <= 0.0)
                continue;
            const Eigen::Vector3d w = tip_velocity(i, p, v);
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
        out = aba_backward(tau, any ? &tc : nullptr);
    }

    /* CompliantContact.end_step */
    void end_step(const Eigen::Ref<const Vec> &q, const Eigen::Ref<const Vec> &v)
    {
        std::fill(forces, forces + 3 * frames.size(), 0.0);
        w_next.clear();
        double r = reach();
        bool any = false;
        aba_forward(q, v);
        q_end = q;
        v_end = v;
        forward_at_end = true;         /* the next sub-step's first stage starts from it (step) */
        for (size_t i = 0; i < frames.size(); i++) {
            const Eigen::Vector3d p = tip_position(i);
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
            const Eigen::Vector3d w = tip_velocity(i, p, v);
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
            if (!(forward_at_end && q == q_end && v == v_end))   /* first_acceleration */
                aba_forward(q, v);
            a1 = aba_backward(tau, has_tc0 ? &tc0 : nullptr);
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
