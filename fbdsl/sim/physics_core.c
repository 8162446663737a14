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
#include <stddef.h>

typedef struct {
    double x, y;
} fbsim_vect;

typedef struct {
    size_t group;                 /* cpGroup: uintptr_t */
    unsigned int categories, mask;
} fbsim_filter;

typedef struct {
    const void *shape;
    fbsim_vect point;
    double distance;
    fbsim_vect gradient;
} fbsim_point_info;

typedef struct {
    const void *shape;
    fbsim_vect point, normal;
    double alpha;
} fbsim_segment_info;

typedef struct {
    double (*body_get_angle)(const void *body);
    fbsim_vect (*body_get_velocity)(const void *body);
    double (*body_get_angular_velocity)(const void *body);
    void (*body_set_velocity)(void *body, fbsim_vect v);
    void (*body_set_angular_velocity)(void *body, double w);
    void (*space_step)(void *space, double dt);
    fbsim_vect (*body_local_to_world)(const void *body, fbsim_vect point);
    const void *(*space_point_query_nearest)(void *space, fbsim_vect point, double max_dist,
                                             fbsim_filter filter, fbsim_point_info *out);
    const void *(*space_segment_query_first)(void *space, fbsim_vect start, fbsim_vect end,
                                             double radius, fbsim_filter filter,
                                             fbsim_segment_info *out);
    void *(*shape_get_user_data)(const void *shape);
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
void fbsim_ranges(const fbsim_chipmunk *cp, void *space, const void *body,
                  const double *mounts, int n, double cast, size_t group, double *range,
                  void **hit);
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

/* The IR ring's ray casts (IRRing.ranges): per sensor i with mounting point
 * (mounts[3i], mounts[3i+1]) and direction mounts[3i+2] (radians, body frame), range[i] =
 * 0 when the mounting point is inside a shape, INFINITY with hit[i] = NULL when nothing is
 * hit within ``cast``, else alpha * cast and hit[i] = the hit shape's user data (pymunk's
 * handle of the Shape).  Queries exclude ``group`` (the robot's). */
void fbsim_ranges(const fbsim_chipmunk *cp, void *space, const void *body,
                  const double *mounts, int n, double cast, size_t group, double *range,
                  void **hit)
{
    fbsim_filter filter;
    fbsim_point_info pinfo;
    fbsim_segment_info sinfo;
    double angle = cp->body_get_angle(body);
    int i;
    filter.group = group;
    filter.categories = 0xFFFFFFFFu;
    filter.mask = 0xFFFFFFFFu;
    for (i = 0; i < n; i++) {
        fbsim_vect mount, origin, end;
        double direction;
        const void *inside, *first;
        mount.x = mounts[3 * i];
        mount.y = mounts[3 * i + 1];
        origin = cp->body_local_to_world(body, mount);
        direction = angle + mounts[3 * i + 2];
        end.x = origin.x + cast * cos(direction);
        end.y = origin.y + cast * sin(direction);
        hit[i] = NULL;
        inside = cp->space_point_query_nearest(space, origin, 0.0, filter, &pinfo);
        if (inside != NULL && pinfo.distance <= 0.0) {
            range[i] = 0.0;
            continue;
        }
        first = cp->space_segment_query_first(space, origin, end, 0.0, filter, &sinfo);
        if (first == NULL) {
            range[i] = INFINITY;
            continue;
        }
        range[i] = sinfo.alpha * cast;
        hit[i] = cp->shape_get_user_data(first);
    }
}
