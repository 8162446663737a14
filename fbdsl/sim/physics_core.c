/* The harness's physics substeps in C: wheel slew, control-body velocity, Chipmunk's
 * cpSpaceStep, odometry and battery energy, for n substeps of one control period.
 *
 * The same operations in the same order as the Python of fbdsl/sim/robot.py (Koala.drive,
 * Koala.after_step, Odometry.integrate) and fbdsl/sim/battery.py (Battery.step), calling
 * the same libm functions, built with -ffp-contract=off -fno-builtin (no fused multiply-add,
 * no pow(x, 2) -> x * x, no sin/cos -> sincos): so the same doubles, bit for bit, as the
 * Python fallback (fbdsl/sim/core.py).  Chipmunk is reached through the function pointers
 * pymunk's cffi module exposes; this file includes no Chipmunk header.
 */
#include <math.h>

typedef struct {
    double x, y;
} fbsim_vect;

typedef struct {
    double (*body_get_angle)(const void *body);
    fbsim_vect (*body_get_velocity)(const void *body);
    double (*body_get_angular_velocity)(const void *body);
    void (*body_set_velocity)(void *body, fbsim_vect v);
    void (*body_set_angular_velocity)(void *body, double w);
    void (*space_step)(void *space, double dt);
} fbsim_chipmunk;

/* State s[]: the robot's wheels, accelerations, encoder wheels, odometry, battery energy. */
enum {
    S_WHEEL_L, S_WHEEL_R, S_ACCEL_L, S_ACCEL_R, S_STEP_L, S_STEP_R,
    S_ODO_X, S_ODO_Y, S_ODO_THETA, S_ENERGY, S_COUNT
};

/* Constants k[]: robot and battery model (see Koala.__init__ and Battery.__init__). */
enum {
    K_ACCEL, K_TRACK, K_COMMANDED, K_MASS, K_BAT_TRACK, K_TURN_MOMENT, K_OMEGA_REF,
    K_ROLL, K_ETA, K_K_CU, K_IDLE, K_COUNT
};

int fbsim_layout(int which);
void fbsim_advance(const fbsim_chipmunk *cp, void *space, void *body, void *control,
                   double *s, const double *k, double command_l, double command_r,
                   double dt, int n);

/* Called through a pointer so the compiler cannot replace pow(f, 2.0) by f * f (Python's
 * f**2 calls libm's pow). */
static double (*volatile power_fn)(double, double) = pow;

int fbsim_layout(int which)
{
    return which == 0 ? S_COUNT : K_COUNT;
}

/* max(-limit, min(limit, d)) with Python's builtin semantics. */
static double slew(double d, double limit)
{
    double low = -limit;
    if (!(d < limit)) {
        d = limit;
    }
    if (!(d > low)) {
        d = low;
    }
    return d;
}

static double positive(double p)
{
    return p > 0.0 ? p : 0.0;
}

void fbsim_advance(const fbsim_chipmunk *cp, void *space, void *body, void *control,
                   double *s, const double *k, double command_l, double command_r,
                   double dt, int n)
{
    int i;
    for (i = 0; i < n; i++) {
        /* Koala.drive */
        double limit = k[K_ACCEL] * dt;
        double dv, v_left, v_right, theta, c, sn, v, half, track, wl, wr, mid, w;
        double omega, turn, halfm, force, p, power;
        fbsim_vect vel, cv;
        dv = slew(command_l - s[S_WHEEL_L], limit);
        v_left = s[S_WHEEL_L] + dv;
        s[S_WHEEL_L] = v_left;
        s[S_ACCEL_L] = dv / dt;
        dv = slew(command_r - s[S_WHEEL_R], limit);
        v_right = s[S_WHEEL_R] + dv;
        s[S_WHEEL_R] = v_right;
        s[S_ACCEL_R] = dv / dt;
        theta = cp->body_get_angle(body);
        vel = cp->body_get_velocity(body);
        c = cos(theta);
        sn = sin(theta);
        v = vel.x * c + vel.y * sn;
        track = k[K_TRACK];
        half = 0.5 * track * cp->body_get_angular_velocity(body);
        s[S_STEP_L] = v - half;
        s[S_STEP_R] = v + half;
        v = 0.5 * (v_left + v_right);
        cv.x = v * c;
        cv.y = v * sn;
        cp->body_set_velocity(control, cv);
        cp->body_set_angular_velocity(control, (v_right - v_left) / track);

        /* World.step */
        cp->space_step(space, dt);

        /* Koala.after_step, Odometry.integrate */
        if (k[K_COMMANDED] != 0.0) {
            wl = s[S_WHEEL_L];
            wr = s[S_WHEEL_R];
        } else {
            wl = s[S_STEP_L];
            wr = s[S_STEP_R];
        }
        v = 0.5 * (wl + wr);
        w = (wr - wl) / track;
        mid = s[S_ODO_THETA] + 0.5 * w * dt;
        s[S_ODO_X] += v * cos(mid) * dt;
        s[S_ODO_Y] += v * sin(mid) * dt;
        s[S_ODO_THETA] += w * dt;

        /* Battery.step */
        wl = s[S_WHEEL_L] / 1000.0;
        wr = s[S_WHEEL_R] / 1000.0;
        omega = (wr - wl) / k[K_BAT_TRACK];
        turn = k[K_TURN_MOMENT] / k[K_BAT_TRACK] * tanh(omega / k[K_OMEGA_REF]);
        halfm = k[K_MASS] * 0.5;
        force = halfm * (s[S_ACCEL_L] / 1000.0) + k[K_ROLL] * tanh(wl / 0.005) - turn;
        p = force * wl;
        power = k[K_IDLE] + (positive(p) / k[K_ETA] + k[K_K_CU] * power_fn(force, 2.0));
        force = halfm * (s[S_ACCEL_R] / 1000.0) + k[K_ROLL] * tanh(wr / 0.005) + turn;
        p = force * wr;
        power += positive(p) / k[K_ETA] + k[K_K_CU] * power_fn(force, 2.0);
        s[S_ENERGY] += power * dt;
    }
}
