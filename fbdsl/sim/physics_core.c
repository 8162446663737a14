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
    double l, b, r, t;
} fbsim_bb;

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
    fbsim_bb (*shape_get_bb)(const void *shape);
    void (*space_bb_query)(void *space, fbsim_bb bb, fbsim_filter filter,
                           void (*func)(const void *shape, void *data), void *data);
    double (*shape_point_query)(const void *shape, fbsim_vect p, fbsim_point_info *out);
    void *(*shape_get_body)(const void *shape);
    fbsim_vect (*circle_get_offset)(const void *shape);
    double (*circle_get_radius)(const void *shape);
    int (*poly_get_count)(const void *shape);
    fbsim_vect (*poly_get_vert)(const void *shape, int i);
    double (*poly_get_radius)(const void *shape);
    fbsim_vect (*segment_get_a)(const void *shape);
    fbsim_vect (*segment_get_b)(const void *shape);
    double (*segment_get_radius)(const void *shape);
} fbsim_chipmunk;

/* State s[]: the robot's wheels, accelerations, encoder wheels, odometry, battery energy
 * (total and its idle share). */
enum {
    S_WHEEL_L, S_WHEEL_R, S_ACCEL_L, S_ACCEL_R, S_STEP_L, S_STEP_R,
    S_ODO_X, S_ODO_Y, S_ODO_THETA, S_ENERGY, S_IDLE, S_COUNT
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
int fbsim_min_clearance(const fbsim_chipmunk *cp, void *space, const void *robot,
                        const void *const *shapes, const int *kinds, int n, double within,
                        double *out);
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
        s[S_IDLE] += k[K_IDLE] * dt;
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

/* World.min_clearance for a polygon robot: the smallest clearance (World.clearance) from
 * ``robot`` to the obstacles among the shapes cpSpaceBBQuery finds within ``within`` of
 * its bounding box, in the order it finds them, starting from ``within``.  shapes[0..n)
 * are the obstacles with kinds[i] 0 = circle, 1 = polygon, 2 = segment; other shapes are
 * not obstacles.  Returns 0, or -1 when more shapes were found than it holds (the caller
 * then computes it in Python). */
enum { MAX_FOUND = 1024, MAX_VERTS = 64 };

typedef struct {
    const void *shape[MAX_FOUND];
    int count;
} fbsim_found;

static void collect(const void *shape, void *data)
{
    fbsim_found *found = (fbsim_found *)data;
    if (found->count < MAX_FOUND) {
        found->shape[found->count] = shape;
    }
    found->count++;
}

/* World-space vertices and rounding radius of a polygon (kind 1) or segment (kind 2). */
static int vertices(const fbsim_chipmunk *cp, const void *shape, int kind, fbsim_vect *v,
                    double *radius)
{
    const void *body = cp->shape_get_body(shape);
    int i, count;
    if (kind == 2) {
        v[0] = cp->body_local_to_world(body, cp->segment_get_a(shape));
        v[1] = cp->body_local_to_world(body, cp->segment_get_b(shape));
        *radius = cp->segment_get_radius(shape);
        return 2;
    }
    count = cp->poly_get_count(shape);
    if (count > MAX_VERTS) {
        return -1;
    }
    for (i = 0; i < count; i++) {
        v[i] = cp->body_local_to_world(body, cp->poly_get_vert(shape, i));
    }
    *radius = cp->poly_get_radius(shape);
    return count;
}

static double lesser(double best, double x)
{
    return x < best ? x : best;    /* Python's min(best, x) */
}

int fbsim_min_clearance(const fbsim_chipmunk *cp, void *space, const void *robot,
                        const void *const *shapes, const int *kinds, int n, double within,
                        double *out)
{
    static fbsim_found found;
    fbsim_vect rv[MAX_VERTS], ov[MAX_VERTS];
    fbsim_point_info info;
    fbsim_filter filter;
    fbsim_bb bb = cp->shape_get_bb(robot), query;
    double best = within, rr, orad;
    int rcount, i, j, k;
    rcount = vertices(cp, robot, 1, rv, &rr);
    if (rcount < 0) {
        return -1;
    }
    query.l = bb.l - within;
    query.b = bb.b - within;
    query.r = bb.r + within;
    query.t = bb.t + within;
    filter.group = 0;
    filter.categories = 0xFFFFFFFFu;
    filter.mask = 0xFFFFFFFFu;
    found.count = 0;
    cp->space_bb_query(space, query, filter, collect, &found);
    if (found.count > MAX_FOUND) {
        return -1;
    }
    for (i = 0; i < found.count; i++) {
        const void *other = found.shape[i];
        int kind = -1;
        double c;
        for (k = 0; k < n; k++) {
            if (shapes[k] == other) {
                kind = kinds[k];
                break;
            }
        }
        if (kind < 0) {
            continue;                  /* not an obstacle */
        }
        if (kind == 0) {
            fbsim_vect centre = cp->body_local_to_world(cp->shape_get_body(other),
                                                        cp->circle_get_offset(other));
            c = cp->shape_point_query(robot, centre, &info) - cp->circle_get_radius(other);
        } else {
            int ocount = vertices(cp, other, kind, ov, &orad);
            if (ocount < 0) {
                return -1;
            }
            c = INFINITY;
            for (j = 0; j < rcount; j++) {
                c = lesser(c, cp->shape_point_query(other, rv[j], &info) - rr);
            }
            for (j = 0; j < ocount; j++) {
                c = lesser(c, cp->shape_point_query(robot, ov[j], &info) - orad);
            }
        }
        best = lesser(best, c);
    }
    *out = best;
    return 0;
}
