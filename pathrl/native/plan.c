/* pathrl's planning rules in C: the actor's forward (pathrl.agents.PolicyNet, as pathrl.scalar.NumpyPolicy
 * reads it from policy.pt2) and one path's flight (pathrl.scalar.fly_one: a port of pathrl.dynamics, the
 * vehicle's step and the outcome rules, SPEC sections 1 and 3; tests/test_dynamics.py checks it). Built and loaded by pathrl.native (cc -O3 -std=c99 -shared -fPIC); libm only.
 *
 * The forward is float32 like the PyTorch actor's (the features in double, then rounded); each layer is
 * computed four inputs at a time (h[j] += (w[i][j] x[i] + w[i+1][j] x[i+1]) + (...), the weights stored
 * input-major), a fixed order the compiler vectorises over j without reassociating a sum: the result agrees
 * with numpy's and PyTorch's to float32 rounding, not to the bit. The flight is double, operation for
 * operation fly_one's. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

typedef struct {
    int n_layers;         /* Linear layers (the last one has one output) */
    int *sizes;           /* n_layers + 1: inputs, hidden widths..., 1 */
    float *params;        /* per layer: weights input-major [in][out], then the bias [out] */
    float *a, *b;         /* two buffers of the widest layer */
    double inv_length, time_scale, inv_edge, near_scale, max_out; /* near_scale 0: no nearness input */
    int n_points;         /* relative features: the goal and the zones, (x, y, r) each */
    double *points;
} pathrl_net;

void pathrl_net_free(pathrl_net *net) {
    if (!net) return;
    free(net->sizes);
    free(net->params);
    free(net->a);
    free(net->b);
    free(net->points);
    free(net);
}

/* A copy of the actor: sizes [n_layers + 1], params as described above (all layers, in order). */
pathrl_net *pathrl_net_new(int n_layers, const int *sizes, const float *params, double inv_length,
                           double time_scale, double inv_edge, double near_scale, double max_out, int n_points,
                           const double *points) {
    pathrl_net *net = calloc(1, sizeof(pathrl_net));
    if (!net) return NULL;
    long n_params = 0;
    int widest = 1;
    for (int l = 0; l < n_layers; l++) {
        n_params += (long)sizes[l] * sizes[l + 1] + sizes[l + 1];
        if (sizes[l] > widest) widest = sizes[l];
        if (sizes[l + 1] > widest) widest = sizes[l + 1];
    }
    net->n_layers = n_layers;
    net->sizes = malloc(sizeof(int) * (n_layers + 1));
    net->params = malloc(sizeof(float) * n_params);
    net->a = malloc(sizeof(float) * widest);
    net->b = malloc(sizeof(float) * widest);
    net->points = malloc(sizeof(double) * 3 * (n_points > 0 ? n_points : 1));
    if (!net->sizes || !net->params || !net->a || !net->b || !net->points) {
        pathrl_net_free(net);
        return NULL;
    }
    memcpy(net->sizes, sizes, sizeof(int) * (n_layers + 1));
    memcpy(net->params, params, sizeof(float) * n_params);
    if (n_points > 0) memcpy(net->points, points, sizeof(double) * 3 * n_points);
    net->inv_length = inv_length;
    net->time_scale = time_scale;
    net->inv_edge = inv_edge;
    net->near_scale = near_scale;
    net->max_out = max_out;
    net->n_points = n_points;
    return net;
}

/* The heading change (rad) for one observation (x, y, phi, t): NumpyPolicy.decide. */
double pathrl_decide(const pathrl_net *net, double x, double y, double phi, double t) {
    float *in = net->a, *out = net->b;
    double c = cos(phi), s = sin(phi);
    int n = net->n_points;
    in[0] = (float)(x * net->inv_length);
    in[1] = (float)(y * net->inv_length);
    in[2] = (float)c;
    in[3] = (float)s;
    in[4] = (float)(t * net->time_scale - 1.0);
    for (int k = 0; k < n; k++) {
        const double *p = net->points + 3 * k;
        double dx = p[0] - x, dy = p[1] - y;
        double d = sqrt(dx * dx + dy * dy + 1e-6);
        in[5 + k] = (float)((c * dx + s * dy) / d);
        in[5 + n + k] = (float)((c * dy - s * dx) / d);
        in[5 + 2 * n + k] = (float)((d - p[2]) * net->inv_edge);
        if (net->near_scale > 0.0) in[5 + 3 * n + k] = (float)exp(-(d - p[2]) / net->near_scale);
    }
    const float *w = net->params;
    for (int l = 0; l < net->n_layers; l++) {
        int n_in = net->sizes[l], n_out = net->sizes[l + 1];
        const float *bias = w + (long)n_in * n_out;
        for (int j = 0; j < n_out; j++) out[j] = 0.0f;
        int i = 0;
        for (; i + 4 <= n_in; i += 4) { /* four inputs a pass: a quarter of the loads and stores of out */
            const float x0 = in[i], x1 = in[i + 1], x2 = in[i + 2], x3 = in[i + 3];
            const float *r0 = w + (long)i * n_out, *r1 = r0 + n_out, *r2 = r1 + n_out, *r3 = r2 + n_out;
            for (int j = 0; j < n_out; j++) out[j] += (r0[j] * x0 + r1[j] * x1) + (r2[j] * x2 + r3[j] * x3);
        }
        for (; i < n_in; i++) {
            const float xi = in[i];
            const float *row = w + (long)i * n_out;
            for (int j = 0; j < n_out; j++) out[j] += row[j] * xi;
        }
        for (int j = 0; j < n_out; j++) out[j] += bias[j];
        if (l < net->n_layers - 1)
            for (int j = 0; j < n_out; j++) out[j] = out[j] > 0.0f ? out[j] : 0.0f;
        w = bias + n_out;
        float *swap = in;
        in = out;
        out = swap;
    }
    return net->max_out * tanh((double)in[0]);
}

enum { RUNNING = 0, SUCCESS = 1, COLLISION = 2, OUT_OF_BOUNDS = 3, TIMEOUT = 4 }; /* pathrl.outcomes.Outcome */

/* Fly one path from (x, y) with initial heading phi: fly_one. zones: (cx, cy, r) each; world: x0, x1, y0, y1.
 * points: room for max_steps + 1 points (x, y), filled from the start to the last point flown; *steps: the
 * steps flown. Returns the outcome code. */
int pathrl_fly(const pathrl_net *net, int n_zones, const double *zones, double gx, double gy, double r_goal,
               const double *world, double x, double y, double phi, double step, double max_turn, int max_steps,
               double *points, int *steps) {
    const double two_pi = 2.0 * M_PI;
    points[0] = x;
    points[1] = y;
    for (int k = 0; k < max_steps; k++) {
        double a = pathrl_decide(net, x, y, phi, (double)k);
        a = a < -max_turn ? -max_turn : (a > max_turn ? max_turn : a);
        phi += a;
        if (phi > M_PI) phi -= two_pi;
        if (phi <= -M_PI) phi += two_pi;
        double x1 = x + cos(phi) * step, y1 = y + sin(phi) * step;
        points[2 * (k + 1)] = x1;
        points[2 * (k + 1) + 1] = y1;
        double abx = x1 - x, aby = y1 - y;
        double len2 = abx * abx + aby * aby;
        if (len2 < 1e-12) len2 = 1e-12;
        int code = RUNNING;
        for (int z = 0; z < n_zones; z++) { /* collision beats success beats leaving the world beats time */
            double acx = zones[3 * z] - x, acy = zones[3 * z + 1] - y;
            double u = (acx * abx + acy * aby) / len2;
            u = u < 0.0 ? 0.0 : (u > 1.0 ? 1.0 : u);
            if (hypot(acx - u * abx, acy - u * aby) < zones[3 * z + 2]) {
                code = COLLISION;
                break;
            }
        }
        if (code == RUNNING) {
            double acx = gx - x, acy = gy - y;
            double u = (acx * abx + acy * aby) / len2;
            u = u < 0.0 ? 0.0 : (u > 1.0 ? 1.0 : u);
            if (hypot(acx - u * abx, acy - u * aby) <= r_goal)
                code = SUCCESS;
            else if (!(world[0] <= x1 && x1 <= world[1] && world[2] <= y1 && y1 <= world[3]))
                code = OUT_OF_BOUNDS;
            else if (k + 1 >= max_steps)
                code = TIMEOUT;
        }
        if (code != RUNNING) {
            *steps = k + 1;
            return code;
        }
        x = x1;
        y = y1;
    }
    *steps = max_steps;
    return TIMEOUT;
}
