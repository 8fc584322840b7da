/* Template of a solver-side adapter for the foldwing coupling protocol (JSON lines on
 * stdin/stdout, docs/coupling-protocol.md). This one serves an analytic load law, a spring and
 * damper per hinge:  Q_i = -k_i (theta_i - n_i) - c_i omega_i   [N*m]
 * A CFD adapter keeps the same loop: on "advance" move the mesh to q, march the flow from
 * t - dt to t, integrate the wall loads into hinge moments (virtual work); on "checkpoint" /
 * "restore" save / reload the flow fields; on "finalize" write and close.
 * Build: gcc -std=c11 -Wall -Werror -O2 -ffp-contract=off -o analytic_peer analytic_peer.c
 * Run:   analytic_peer k1 k2 c1 c2 n1 n2   (N*m/rad, N*m*s/rad, rad)                       */
#define _POSIX_C_SOURCE 200809L
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static double P[6];                                /* k1 k2 c1 c2 n1 n2 */

static void reply(const char *json) { fputs(json, stdout); fputc('\n', stdout); fflush(stdout); }

static int is(const char *line, const char *type) {  /* foldwing writes compact JSON */
    char key[64];
    snprintf(key, sizeof key, "\"type\":\"%s\"", type);
    return strstr(line, key) != NULL;
}

static int pair(const char *line, const char *key, double v[2]) {  /* "key":[a,b] */
    const char *p = strstr(line, key);
    char *end;
    if (!p) return 0;
    v[0] = strtod(p + strlen(key), &end);
    if (*end != ',') return 0;
    v[1] = strtod(end + 1, &end);
    return *end == ']';
}

int main(int argc, char **argv) {
    char *line = NULL, out[160];
    size_t cap = 0;
    if (argc != 7) { fprintf(stderr, "usage: %s k1 k2 c1 c2 n1 n2\n", argv[0]); return 2; }
    for (int i = 0; i < 6; i++) P[i] = strtod(argv[i + 1], NULL);
    while (getline(&line, &cap, stdin) > 0) {
        double q[2], qd[2];
        if (is(line, "hello")) {
            reply("{\"type\":\"hello\",\"protocol\":1,\"peer\":\"analytic_peer.c\"}");
        } else if (is(line, "initialize")) {
            reply("{\"type\":\"ready\"}");
        } else if (is(line, "advance")) {
            if (!pair(line, "\"q\":[", q) || !pair(line, "\"qd\":[", qd)) {
                reply("{\"type\":\"error\",\"message\":\"advance without q or qd\"}");
                continue;
            }
            snprintf(out, sizeof out, "{\"type\":\"loads\",\"moment\":[%.17g,%.17g]}",
                     -P[0] * (q[0] - P[4]) - P[2] * qd[0], -P[1] * (q[1] - P[5]) - P[3] * qd[1]);
            reply(out);
        } else if (is(line, "checkpoint") || is(line, "restore")) {
            reply("{\"type\":\"ok\"}");          /* a pure load law has no state to save */
        } else if (is(line, "finalize")) {
            reply("{\"type\":\"bye\"}");
            break;
        } else {
            reply("{\"type\":\"error\",\"message\":\"unknown request\"}");
        }
    }
    free(line);
    return 0;
}
