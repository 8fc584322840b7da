/* harness.c -- a fake Fluent that drives a generated motion.c the way Fluent calls it.
 *
 * Unity build: this file includes the rendered motion.c (so it can look at the UDF's static
 * state); build with  gcc -std=c99 -I<stub> -I<case folder> harness.c -lm.
 *
 * Per Fluent time step k = 1..steps:
 *   1. the mesh update: both DEFINE_CG_MOTION functions called `calls` times (all answers must
 *      be identical), then the harness moves each zone as a rigid body: rotation by |omega| dt
 *      about omega through the zone's reference point, which moves by vel dt. The reference
 *      points start at the CG locations of the journal (config keys cg_wing, cg_plate).
 *   2. the end of the step: DEFINE_EXECUTE_AT_END (again every `dup_every` steps: the UDF
 *      must ignore the repeat).
 * Before step 1 the flow initialization calls DEFINE_INIT (with Data_Valid_P() =
 * data_valid_init: the UDF must not ask for forces when it is 0) and, with check_case 1, the
 * case check (DEFINE_ON_DEMAND) on zones of the types `types` (wing, plate, inlet, outlet;
 * -1 = no such zone). At step `restart_step` the state is written with the write-data hook
 * of `restart_format` (0 legacy DEFINE_RW_FILE, 1 CFF DEFINE_RW_HDF_FILE through the stub
 * hdfio.h), the UDF's memory wiped (a new Fluent process) and, if restart_read is 1, read
 * back with the matching read-data hook.
 *
 * The flow's loads come from an analytic spring-damper law
 *   Q_i = -k_i (theta_i - neutral_i) - c_i omega_i,
 * or, with FW_LOADS_FDS set (serial only), from another process that is sent the same state
 * (see external_moments: the shipped sample histories get the panel model's moments so);
 * theta from the harness's own mesh pose, omega the UDF state's rate: the wing carries one
 * force at a point of the wing, the plate one at a point of the plate, sized so that the
 * generalized moments about the mesh's current hinge lines are Q1 and Q2. A UDF using a wrong
 * reference point or a stale axis direction gets other moments. Each zone's force is spread
 * over H_FACES wall faces (shares of the force at centroids around the point, so the faces
 * add up to the same force and moment about any point), each face's force split into a
 * pressure part F_P A along its area vector and a viscous part -SV_WALL_SHEAR across it: a
 * UDF with a wrong sign on either part, or one that ignores a part, gets other moments.
 * Compute_Force_And_Moment sums the same faces.
 *
 * Parallel builds (-DRP_HOST=1 / -DRP_NODE=1): one process per role, connected by pipes given
 * in the environment (FW_MYID, FW_N_NODES, FW_TO_NODE_FDS = host write fds or node read fd,
 * FW_TO_HOST_FD = node 0 write fd or host read fd; for the global reductions among the nodes
 * FW_PEER_IN_FDS / FW_PEER_OUT_FDS = node 0's read / write fds to nodes 1.. or a node's fds
 * from / to node 0). Every node holds a partition of each wall's faces: the faces it owns
 * (owner table H_OWNER; with 3 nodes one node owns no face of the wing and another none of
 * the plate) and shadows of some faces another node owns (a partition boundary: the face is
 * on both partitions, PRINCIPAL_FACE_P is true on its owner only). A UDF that counts the
 * shadows counts those faces twice. Compute_Force_And_Moment answers either way Fluent's
 * routine might (config key cfm_reduces): 0 = the node's own faces (its partition's share),
 * 1 = the whole zone on every node (reduced already). The generated UDF sums the faces
 * itself and must give the same moments under both.
 *
 * Outputs in the working directory: hinge_history.csv (written by the UDF), mesh-<role>.csv
 * (the mesh angles per step), state-<role>.txt (the final UDF state, hex floats) and, with
 * report 1 (serial), Fluent's report file fw-loads.out: the same loads as report definitions
 * (force, moment about the journal's P1 and P2, per zone) every step.
 */
#define _POSIX_C_SOURCE 200809L   /* fdopen, for FW_LOADS_FDS */
#include "motion.c"

#include <errno.h>
#include <stdarg.h>
#include <unistd.h>

#ifndef FW_HARNESS_ROLE
#if RP_HOST
#define FW_HARNESS_ROLE "host"
#elif RP_NODE
#define FW_HARNESS_ROLE "node"
#else
#define FW_HARNESS_ROLE "serial"
#endif
#endif

int myid = 0;

static int h_step = 0;
static double h_time = 0.0, h_dt = 0.002;
static Thread h_outlet = {.id = 10, .type = THREAD_F_POUTLET};
static Thread h_inlet = {.id = 9, .type = THREAD_F_VINLET};
static Thread h_plate = {.id = 8, .type = THREAD_F_WALL}, h_wing = {.id = 7, .type = THREAD_F_WALL};
static Domain h_domain = {1, NULL};
static int h_valid = 1, h_case_ok = -1, h_n_nodes_total = 1;
static double h_k[2], h_c[2], h_neutral[2], h_a2[3], h_a1p[3], h_r0[3][3];
static double h_Rw[3][3], h_cw[3], h_Rp[3][3], h_cp[3];
static const double H_WING_POINT[3] = {0.05, 0.0, 0.7};   /* wing CAD axes, from P1 */
static const double H_PLATE_POINT[3] = {0.1, 0.0, 0.05};  /* plate axes, from P2 */

static void die(const char *msg)
{
    fprintf(stderr, "harness (%s %d): %s\n", FW_HARNESS_ROLE, myid, msg);
    exit(3);
}

/* ---- the Fluent API the UDF calls ---- */
void Message(const char *format, ...)
{
    va_list ap;
    va_start(ap, format);
    vfprintf(stderr, format, ap);
    va_end(ap);
}

int RP_Get_Integer(const char *name)
{
#if RP_NODE
    die("a node read an RP variable (only the host can)");
#endif
    if (strcmp(name, "time-step") == 0) return h_step;
    if (strcmp(name, FW_ZONE_ID_WING) == 0) return h_wing.id;
    if (strcmp(name, FW_ZONE_ID_PLATE) == 0) return h_plate.id;
    if (strcmp(name, FW_ZONE_ID_INLET) == 0) return h_inlet.id;
    if (strcmp(name, FW_ZONE_ID_OUTLET) == 0) return h_outlet.id;
    die("unknown integer RP variable");
    return 0;
}

void RP_Set_Integer(const char *name, int value)
{
#if RP_NODE
    die("a node set an RP variable (only the host can)");
#endif
    if (strcmp(name, FW_CASE_OK) != 0) die("unknown RP variable set");
    h_case_ok = value;
}

int Data_Valid_P(void)
{
#if RP_HOST
    die("the host asked Data_Valid_P (it holds no mesh data)");
#endif
    return h_valid;
}

/* ---- the stub hdfio.h: one text file per data file, blocks "dataset PATH N" + hex floats.
 * Parallel: a collective of the host and every node (see stub/hdfio.h); hdf_convention picks
 * whose buffer is written / filled. A process that skips the call leaves the others blocked
 * or reading the wrong message (FW_COLLECTIVE tags make that a failure, not a wrong state). */
static int h_hdf_convention = 0;
static FILE *h_collectives = NULL;   /* collectives-<role><id>.txt: every collective, in order */
#define FW_COLLECTIVE 0x5eedf00d

static void collective(const char *name)
{
    if (h_collectives) fprintf(h_collectives, "%s\n", name);
}

#if RP_HOST || RP_NODE
static void to_nodes(void *v, size_t n);
static void to_host(void *v, size_t n);
#endif
#if RP_NODE
static double reduce(double x, int op);
#endif

static void dataset_write(char *filename, const char *path, const real *data, size_t n)
{
    FILE *f = fopen(filename, "a");
    size_t i;
    if (!f) die("cannot write the CFF data file");
    if (!data) die("no data for the complete dataset");
    fprintf(f, "dataset %s %lu\n", path, (unsigned long)n);
    for (i = 0; i < n; i++) fprintf(f, "%a\n", (double)data[i]);
    fclose(f);
}

static void dataset_read(char *filename, const char *path, real *data, size_t n)
{
    FILE *f = fopen(filename, "r");
    char word[32], name[256];
    unsigned long len;
    size_t i;
    double v;
    if (!f) die("cannot read the CFF data file");
    if (!data) die("no buffer for the complete dataset");
    while (fscanf(f, "%31s %255s %lu", word, name, &len) == 3) {
        int match = strcmp(word, "dataset") == 0 && strcmp(name, path) == 0 && len == n;
        for (i = 0; i < len; i++) {
            if (fscanf(f, "%lf", &v) != 1) die("truncated CFF dataset");
            if (match) data[i] = v;
        }
        if (match) break;
    }
    fclose(f);
}

void Write_Complete_User_Dataset(char *filename, const char *path, real *data, size_t n)
{
    collective("Write_Complete_User_Dataset");
#if RP_HOST || RP_NODE
    {
        /* node 0 sends a tag and its buffer to the host; the nodes meet in a barrier */
        int tag = FW_COLLECTIVE;
        real *from0 = malloc(sizeof(real) * n);
        if (!from0) die("out of memory");
        if (RP_HOST || myid == 0) {
            if (RP_NODE) memcpy(from0, data, sizeof(real) * n);
            to_host(&tag, sizeof(tag));
            if (tag != FW_COLLECTIVE) die("Write_Complete_User_Dataset: node 0 did not take part");
            to_host(from0, sizeof(real) * n);
        }
#if RP_NODE
        (void)filename;
        (void)path;
        (void)dataset_write;
        if ((int)reduce(1.0, 0) != h_n_nodes_total)
            die("Write_Complete_User_Dataset: not every node took part");
#else
        dataset_write(filename, path, h_hdf_convention == 0 ? from0 : data, n);
#endif
        free(from0);
    }
#else
    dataset_write(filename, path, data, n);
#endif
}

void Read_Complete_User_Dataset(char *filename, const char *path, real *data, size_t n)
{
    collective("Read_Complete_User_Dataset");
#if RP_HOST || RP_NODE
    {
        /* the host sends every node a tag; the nodes meet in a barrier; the data go to the
         * nodes' buffers (convention 0) or the host's (1) */
        int tag = FW_COLLECTIVE;
        to_nodes(&tag, sizeof(tag));
        if (tag != FW_COLLECTIVE) die("Read_Complete_User_Dataset: the host did not take part");
#if RP_NODE
        if ((int)reduce(1.0, 0) != h_n_nodes_total)
            die("Read_Complete_User_Dataset: not every node took part");
        if (h_hdf_convention == 0) dataset_read(filename, path, data, n);
#else
        if (h_hdf_convention == 1) dataset_read(filename, path, data, n);
#endif
    }
#else
    dataset_read(filename, path, data, n);
#endif
}

real RP_Get_Real(const char *name)
{
    if (strcmp(name, "physical-time-step") == 0) return h_dt;
    die("unknown real RP variable");
    return 0.0;
}

double RP_Get_Double(const char *name)
{
    if (strcmp(name, "flow-time") == 0) return h_time;
    die("unknown double RP variable");
    return 0.0;
}

Domain *Get_Domain(int id)
{
    if (id != 1) die("Get_Domain: only the mixture domain 1 exists");
    return &h_domain;
}

Thread *Lookup_Thread(Domain *domain, int id)
{
    if (domain != &h_domain) die("Lookup_Thread: unknown domain");
    if (id == h_wing.id) return &h_wing;
    if (id == h_plate.id) return &h_plate;
    die("Lookup_Thread: no such zone id");
    return NULL;
}

static void cross(const double *a, const double *b, double *c)
{
    c[0] = a[1] * b[2] - a[2] * b[1];
    c[1] = a[2] * b[0] - a[0] * b[2];
    c[2] = a[0] * b[1] - a[1] * b[0];
}

static double dot(const double *a, const double *b)
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

/* angle of the rotation R about the unit axis a */
static double angle_about(double R[3][3], const double *a)
{
    double v[3] = {0.5 * (R[2][1] - R[1][2]), 0.5 * (R[0][2] - R[2][0]),
                   0.5 * (R[1][0] - R[0][1])};
    return atan2(dot(v, a), 0.5 * (R[0][0] + R[1][1] + R[2][2] - 1.0));
}

/* the mesh's joint angles */
static void mesh_angles(double *th1, double *th2)
{
    double A[3][3], B[3][3];
    int i, j, k;
    *th2 = angle_about(h_Rp, h_a2);
    /* Rot(a1p, th1) = Rp^T Rw R0^T */
    for (i = 0; i < 3; i++)
        for (j = 0; j < 3; j++) {
            A[i][j] = 0.0;
            for (k = 0; k < 3; k++) A[i][j] += h_Rp[k][i] * h_Rw[k][j];
        }
    for (i = 0; i < 3; i++)
        for (j = 0; j < 3; j++) {
            B[i][j] = 0.0;
            for (k = 0; k < 3; k++) B[i][j] += A[i][k] * h_r0[j][k];
        }
    *th1 = angle_about(B, h_a1p);
}

/* the loads from another process (serial harness, FW_LOADS_FDS = "read_fd,write_fd"): one
 * line "theta1 theta2 omega1 omega2" (hex floats) out, one line "Q1 Q2" back; a state asked
 * twice in a row is answered from the last reply */
static FILE *h_loads_in = NULL, *h_loads_out = NULL;
static double h_loads_key[4], h_loads_reply[2];
static int h_loads_asked = 0;

static void open_loads(void)
{
    const char *spec = getenv("FW_LOADS_FDS");
    int rfd, wfd;
    if (!spec) return;
    if (RP_HOST || RP_NODE) die("FW_LOADS_FDS is for the serial harness");
    if (sscanf(spec, "%d,%d", &rfd, &wfd) != 2) die("FW_LOADS_FDS must be read_fd,write_fd");
    h_loads_in = fdopen(rfd, "r");
    h_loads_out = fdopen(wfd, "w");
    if (!h_loads_in || !h_loads_out) die("cannot open the FW_LOADS_FDS pipes");
}

static int external_moments(double th1, double th2, double *Q1, double *Q2)
{
    double key[4] = {th1, th2, fw_S.y[2], fw_S.y[3]};
    if (!h_loads_out) return 0;
    if (!h_loads_asked || memcmp(key, h_loads_key, sizeof(key))) {
        fprintf(h_loads_out, "%a %a %a %a\n", key[0], key[1], key[2], key[3]);
        fflush(h_loads_out);
        if (fscanf(h_loads_in, "%lf %lf", &h_loads_reply[0], &h_loads_reply[1]) != 2)
            die("no loads from the FW_LOADS_FDS process");
        memcpy(h_loads_key, key, sizeof(key));
        h_loads_asked = 1;
    }
    *Q1 = h_loads_reply[0];
    *Q2 = h_loads_reply[1];
    return 1;
}

static void analytic_moments(double *Q1, double *Q2)
{
    double th1, th2;
    mesh_angles(&th1, &th2);
    if (external_moments(th1, th2, Q1, Q2)) return;
    *Q1 = -h_k[0] * (th1 - h_neutral[0]) - h_c[0] * fw_S.y[2];
    *Q2 = -h_k[1] * (th2 - h_neutral[1]) - h_c[1] * fw_S.y[3];
}

/* force F at point p such that a . ((p - c) x F) = Q */
static void force_for(double Q, const double *a, const double *p, const double *c, double *F)
{
    double r[3] = {p[0] - c[0], p[1] - c[1], p[2] - c[2]}, u[3];
    double uu;
    int i;
    cross(a, r, u);
    uu = dot(u, u);
    for (i = 0; i < 3; i++) F[i] = Q * u[i] / uu;
}

/* the load of zone z (0 wing, 1 plate): force F at point p */
static void zone_load(int z, double *F, double *p)
{
    double Q1, Q2, a1[3], pw[3], pp[3], Fw[3], Fp[3], mw[3], r[3], Q2_rest;
    int i;
    analytic_moments(&Q1, &Q2);
    fw_matvec((const double (*)[3])h_Rp, h_a1p, a1);
    fw_matvec((const double (*)[3])h_Rw, H_WING_POINT, pw);
    fw_matvec((const double (*)[3])h_Rp, H_PLATE_POINT, pp);
    for (i = 0; i < 3; i++) {
        pw[i] += h_cw[i];
        pp[i] += h_cp[i];
    }
    force_for(Q1, a1, pw, h_cw, Fw);
    /* the plate load supplies the part of Q2 that the wing load does not */
    for (i = 0; i < 3; i++) r[i] = pw[i] - h_cp[i];
    cross(r, Fw, mw);
    Q2_rest = Q2 - dot(mw, h_a2);
    force_for(Q2_rest, h_a2, pp, h_cp, Fp);
    for (i = 0; i < 3; i++) {
        F[i] = z == 0 ? Fw[i] : Fp[i];
        p[i] = z == 0 ? pw[i] : pp[i];
    }
}

/* ---- the wall faces: each zone's force spread over H_FACES faces ---- */
#define H_FACES 6
static const double H_SHARE[H_FACES] = {0.3, 0.1, 0.25, 0.05, 0.2, 0.1};   /* sum 1 */
static const double H_SPREAD[H_FACES][3] = {   /* centroid offsets (re-centred on the point) */
    {0.02, -0.01, 0.03}, {-0.04, 0.02, 0.01}, {0.01, 0.05, -0.02},
    {0.03, 0.0, -0.05}, {-0.02, -0.03, 0.02}, {0.05, 0.01, 0.04}};
static const double H_AREA[H_FACES][3] = {     /* area vectors, none along a force */
    {1e-3, 2e-4, -3e-4}, {-2e-4, 1.2e-3, 1e-4}, {3e-4, -1e-4, 9e-4},
    {8e-4, 8e-4, 0.0}, {-5e-4, 2e-4, -7e-4}, {1e-4, -9e-4, 4e-4}};
static const int H_OWNER[H_FACES] = {0, 0, 1, 0, 1, 0};   /* node (+ zone) mod n_nodes */
static int h_cfm_reduces = 0;
/* the partition's faces of each zone: its own, then shadows of others' */
static int h_principal[2][2 * H_FACES];
static real h_area[2][2 * H_FACES][3], h_centroid[2][2 * H_FACES][3], h_pressure[2][2 * H_FACES];
static real h_shear[2][2 * H_FACES][3];

static int zone_of(Thread *t)
{
    if (t == &h_wing) return 0;
    if (t == &h_plate) return 1;
    die("not a wall zone with faces");
    return -1;
}

static int owner_of(int z, int k)
{
    return (H_OWNER[k] + z) % h_n_nodes_total;
}

/* face k of zone z (the whole zone): area vector, centroid, pressure, wall shear */
static void zone_face(int z, int k, double *A, double *c, double *pres, double *shear)
{
    double F[3], p[3], mean[3] = {0, 0, 0}, f[3], AA;
    int i, j;
    zone_load(z, F, p);
    for (j = 0; j < H_FACES; j++)
        for (i = 0; i < 3; i++) mean[i] += H_SHARE[j] * H_SPREAD[j][i];
    AA = dot(H_AREA[k], H_AREA[k]);
    for (i = 0; i < 3; i++) {
        A[i] = H_AREA[k][i];
        c[i] = p[i] + H_SPREAD[k][i] - mean[i];
        f[i] = H_SHARE[k] * F[i];
    }
    *pres = dot(f, A) / AA;   /* the normal part of the face force ... */
    for (i = 0; i < 3; i++)   /* ... the rest is viscous: -shear on the wall */
        shear[i] = -(f[i] - *pres * A[i]);
}

void stub_faces(Thread *t)
{
    int z = zone_of(t), k, n = 0, me = RP_NODE ? myid : 0, pass;
    double A[3], c[3], pres, sh[3];
    int i;
#if RP_HOST
    die("the host opened a face loop (it holds no mesh)");
#endif
    if (!h_valid) die("a face loop before the flow data are valid");
    for (pass = 0; pass < 2; pass++)
        for (k = 0; k < H_FACES; k++) {
            int own = owner_of(z, k) == me;
            int shadow = h_n_nodes_total > 1 && k % 2 == 0
                         && owner_of(z, k) == (me + 1) % h_n_nodes_total;
            if (!(pass == 0 ? own : shadow)) continue;
            zone_face(z, k, A, c, &pres, sh);
            h_principal[z][n] = own;
            h_pressure[z][n] = pres;
            for (i = 0; i < 3; i++) {
                h_area[z][n][i] = A[i];
                h_centroid[z][n][i] = c[i];
                h_shear[z][n][i] = sh[i];
            }
            n++;
        }
    t->n_faces = n;
    t->principal = h_principal[z];
    t->area = h_area[z];
    t->centroid = h_centroid[z];
    t->pressure = h_pressure[z];
    t->wall_shear = h_shear[z];
}

real *stub_face_n3v(Thread *t, face_t f, int sv)
{
    if (sv != SV_WALL_SHEAR) die("F_STORAGE_R_N3V: the stub stores SV_WALL_SHEAR only");
    if (f < 0 || f >= t->n_faces) die("F_STORAGE_R_N3V: no such face");
    return t->wall_shear[f];
}

void Compute_Force_And_Moment(Domain *domain, Thread *thread, real *x_ref, real *force,
                              real *moment, cxboolean flag)
{
    double A[3], c[3], pres, sh[3], f[3], r[3], m[3];
    int z, k, i, me = RP_NODE ? myid : 0;
    (void)flag;
    if (domain != &h_domain) die("Compute_Force_And_Moment: unknown domain");
    if (!h_valid) die("Compute_Force_And_Moment called before the flow data are valid");
#if RP_HOST
    die("Compute_Force_And_Moment on the host (this harness's host holds no mesh)");
#endif
    z = zone_of(thread);
    for (i = 0; i < 3; i++) force[i] = moment[i] = 0.0;
    for (k = 0; k < H_FACES; k++) {
        if (!h_cfm_reduces && owner_of(z, k) != me) continue;
        zone_face(z, k, A, c, &pres, sh);
        for (i = 0; i < 3; i++) {
            f[i] = pres * A[i] - sh[i];
            r[i] = c[i] - x_ref[i];
        }
        cross(r, f, m);
        for (i = 0; i < 3; i++) {
            force[i] += f[i];
            moment[i] += m[i];
        }
    }
}

/* ---- host <-> node messages over pipes ---- */
#if RP_HOST || RP_NODE
static int h_node_fds[8], h_n_nodes = 0, h_host_fd = -1;

static void xfer(int fd, void *buf, size_t n, int writing)
{
    char *p = buf;
    while (n > 0) {
        ssize_t k = writing ? write(fd, p, n) : read(fd, p, n);
        if (k < 0 && errno == EINTR) continue;
        if (k <= 0) die("pipe closed");
        p += k;
        n -= (size_t)k;
    }
}

static void to_nodes(void *v, size_t n)
{
#if RP_HOST
    int i;
    for (i = 0; i < h_n_nodes; i++) xfer(h_node_fds[i], v, n, 1);
#else
    xfer(h_node_fds[0], v, n, 0);
#endif
}

void stub_host_to_node_real(real *v, int n)
{
    collective("host_to_node_real");
    to_nodes(v, sizeof(real) * (size_t)n);
}
void stub_host_to_node_int(int *v, int n)
{
    collective("host_to_node_int");
    to_nodes(v, sizeof(int) * (size_t)n);
}

static void to_host(void *v, size_t n)
{
#if RP_HOST
    xfer(h_host_fd, v, n, 0);
#else
    if (myid == 0) xfer(h_host_fd, v, n, 1);
#endif
}

void stub_node_to_host_real(real *v, int n)
{
    collective("node_to_host_real");
    to_host(v, sizeof(real) * (size_t)n);
}
void stub_node_to_host_int(int *v, int n)
{
    collective("node_to_host_int");
    to_host(v, sizeof(int) * (size_t)n);
}

static int parse_fds(const char *text, int *fds, int max)
{
    char *end;
    int n = 0;
    if (!text) return 0;
    for (end = (char *)text; *end && n < max;) {
        fds[n++] = (int)strtol(end, &end, 10);
        while (*end == ',') end++;
    }
    return n;
}

#if RP_NODE
static int h_peer_in[8], h_peer_out[8], h_n_peers = 0;

/* node 0 combines every node's value (op 0: sum, 1: max) and sends the result back */
static double reduce(double x, int op)
{
    double v;
    int i;
    if (myid != 0) {
        xfer(h_peer_out[0], &x, sizeof(x), 1);
        xfer(h_peer_in[0], &x, sizeof(x), 0);
        return x;
    }
    for (i = 0; i < h_n_peers; i++) {
        xfer(h_peer_in[i], &v, sizeof(v), 0);
        x = op == 0 ? x + v : (v > x ? v : x);
    }
    for (i = 0; i < h_n_peers; i++) xfer(h_peer_out[i], &x, sizeof(x), 1);
    return x;
}

real stub_grsum_real(real x)
{
    collective("PRF_GRSUM1");
    return reduce(x, 0);
}
int stub_gihigh_int(int x)
{
    collective("PRF_GIHIGH1");
    return (int)reduce((double)x, 1);
}
#endif

static void setup_pipes(void)
{
    const char *ids = getenv("FW_MYID"), *to_node = getenv("FW_TO_NODE_FDS");
    const char *to_host = getenv("FW_TO_HOST_FD"), *n_nodes = getenv("FW_N_NODES");
    if (!ids || !to_node || !to_host || !n_nodes)
        die("FW_MYID, FW_N_NODES, FW_TO_NODE_FDS, FW_TO_HOST_FD needed");
    myid = RP_HOST ? node_host : atoi(ids);
    h_n_nodes_total = atoi(n_nodes);
    h_n_nodes = parse_fds(to_node, h_node_fds, 8);
    h_host_fd = atoi(to_host);
#if RP_NODE
    h_n_peers = parse_fds(getenv("FW_PEER_IN_FDS"), h_peer_in, 8);
    if (parse_fds(getenv("FW_PEER_OUT_FDS"), h_peer_out, 8) != h_n_peers
        || h_n_peers != (myid == 0 ? h_n_nodes_total - 1 : 1))
        die("FW_PEER_IN_FDS / FW_PEER_OUT_FDS do not match FW_N_NODES");
#endif
}
#endif

/* ---- the driver ---- */
static int h_data_valid_init = 1, h_check_case = 0, h_restart_format = 0, h_types[4];
static int h_report = 0;

/* Fluent's report file fw-loads.out (serial only): per zone the force and the moments about
 * the journal's P1 (stowed) and P2 on the three axes, every step, as Fluent writes it */
static void report_row(FILE *f, int step, const double *p1, const double *p2)
{
    Thread *zones[2] = {&h_wing, &h_plate};
    real F[3], M[3], x[3];
    int z, i, j;
    fprintf(f, "%d", step);
    for (z = 0; z < 2; z++) {
        for (i = 0; i < 3; i++) x[i] = p1[i];
        Compute_Force_And_Moment(&h_domain, zones[z], x, F, M, TRUE);
        for (i = 0; i < 3; i++) fprintf(f, " %.12e", F[i]);
        for (i = 0; i < 3; i++) fprintf(f, " %.12e", M[i]);
        for (i = 0; i < 3; i++) x[i] = p2[i];
        Compute_Force_And_Moment(&h_domain, zones[z], x, F, M, TRUE);
        for (j = 0; j < 3; j++) fprintf(f, " %.12e", M[j]);
    }
    fprintf(f, " %.12e\n", h_time);
}

static FILE *report_open(void)
{
    const char *zone[2] = {"wing", "plate"}, *ax = "xyz";
    FILE *f = fopen("fw-loads.out", "w");
    int z, i, pass;
    if (!f) die("cannot write fw-loads.out");
    fprintf(f, "\"fw-loads\"\n");
    for (pass = 0; pass < 2; pass++) {
        fprintf(f, pass ? "(\"Time Step\"" : "\"Time Step\"");
        for (z = 0; z < 2; z++) {
            for (i = 0; i < 3; i++) fprintf(f, " \"fw-%s-f%c\"", zone[z], ax[i]);
            for (i = 0; i < 3; i++) fprintf(f, " \"fw-%s-m%c-p1\"", zone[z], ax[i]);
            for (i = 0; i < 3; i++) fprintf(f, " \"fw-%s-m%c-p2\"", zone[z], ax[i]);
        }
        fprintf(f, pass ? " \"flow-time\")\n" : " \"flow-time\"\n");
    }
    return f;
}

static void read_config(const char *path, int *steps, int *calls, int *dup_every,
                        int *restart_step, int *restart_read, double *cgw, double *cgp)
{
    h_types[0] = h_types[1] = THREAD_F_WALL;
    h_types[2] = THREAD_F_VINLET;
    h_types[3] = THREAD_F_POUTLET;
    FILE *f = fopen(path, "r");
    char key[64];
    int i;
    if (!f) die("cannot open the config file");
    while (fscanf(f, "%63s", key) == 1) {
        double *dst = NULL;
        int n = 0, *ip = NULL;
        if (!strcmp(key, "steps")) ip = steps;
        else if (!strcmp(key, "calls")) ip = calls;
        else if (!strcmp(key, "dup_every")) ip = dup_every;
        else if (!strcmp(key, "restart_step")) ip = restart_step;
        else if (!strcmp(key, "restart_read")) ip = restart_read;
        else if (!strcmp(key, "data_valid_init")) ip = &h_data_valid_init;
        else if (!strcmp(key, "check_case")) ip = &h_check_case;
        else if (!strcmp(key, "restart_format")) ip = &h_restart_format;
        else if (!strcmp(key, "hdf_convention")) ip = &h_hdf_convention;
        else if (!strcmp(key, "report")) ip = &h_report;
        else if (!strcmp(key, "cfm_reduces")) ip = &h_cfm_reduces;
        else if (!strcmp(key, "types")) {
            for (i = 0; i < 4; i++)
                if (fscanf(f, "%d", &h_types[i]) != 1) die("bad integer in the config");
            continue;
        }
        else if (!strcmp(key, "dt")) { dst = &h_dt; n = 1; }
        else if (!strcmp(key, "k")) { dst = h_k; n = 2; }
        else if (!strcmp(key, "c")) { dst = h_c; n = 2; }
        else if (!strcmp(key, "neutral")) { dst = h_neutral; n = 2; }
        else if (!strcmp(key, "a2")) { dst = h_a2; n = 3; }
        else if (!strcmp(key, "a1p")) { dst = h_a1p; n = 3; }
        else if (!strcmp(key, "r0")) { dst = &h_r0[0][0]; n = 9; }
        else if (!strcmp(key, "cg_wing")) { dst = cgw; n = 3; }
        else if (!strcmp(key, "cg_plate")) { dst = cgp; n = 3; }
        else die("unknown config key");
        if (ip && fscanf(f, "%d", ip) != 1) die("bad integer in the config");
        for (i = 0; i < n; i++)
            if (fscanf(f, "%lf", &dst[i]) != 1) die("bad number in the config");
    }
    fclose(f);
}

static void move_zone(double R[3][3], double *c, const real *vel, const real *omega)
{
    double w = sqrt(omega[0] * omega[0] + omega[1] * omega[1] + omega[2] * omega[2]);
    double axis[3], D[3][3], Rn[3][3];
    int i;
    if (w > 0.0) {
        for (i = 0; i < 3; i++) axis[i] = omega[i] / w;
        fw_rotation(axis, w * h_dt, D);
        fw_matmul((const double (*)[3])D, (const double (*)[3])R, Rn);
        memcpy(R, Rn, sizeof(Rn));
    }
    for (i = 0; i < 3; i++) c[i] += vel[i] * h_dt;
}

static void mesh_update(int calls)
{
    Dynamic_Thread dw = {&h_wing, {0, 0, 0}}, dp = {&h_plate, {0, 0, 0}};
    real vw[3], ww[3], vp[3], wp[3], v2[3], w2[3];
    int call, i;
    for (i = 0; i < 3; i++) {
        dw.cg[i] = h_cw[i];
        dp.cg[i] = h_cp[i];
    }
    for (call = 0; call < calls; call++) {
        real t = h_time + (call % 2 ? 0.0 : 0.5 * h_dt);   /* the time argument varies */
        foldwing_wing_motion(&dw, call ? v2 : vw, call ? w2 : ww, t, h_dt);
        if (call && (memcmp(v2, vw, sizeof(vw)) || memcmp(w2, ww, sizeof(ww))))
            die("the wing motion UDF answered differently within one time step");
        foldwing_plate_motion(&dp, call ? v2 : vp, call ? w2 : wp, t, h_dt);
        if (call && (memcmp(v2, vp, sizeof(vp)) || memcmp(w2, wp, sizeof(wp))))
            die("the plate motion UDF answered differently within one time step");
    }
    move_zone(h_Rw, h_cw, vw, ww);
    move_zone(h_Rp, h_cp, vp, wp);
}

/* a restart is a new Fluent process: the UDF's memory is gone */
static void new_process(void)
{
    memset(&fw_S, 0, sizeof(fw_S));
    memset(fw_R, 0, sizeof(fw_R));
    fw_last_step = -1;
}

static void write_final_state(void)
{
    char name[64];
    FILE *f;
    int i;
    snprintf(name, sizeof(name), "state-%s%d.txt", FW_HARNESS_ROLE, RP_HOST ? 0 : myid);
    f = fopen(name, "w");
    if (!f) die("cannot write the state file");
    fprintf(f, "n %ld\nstatus %d %d\ncase_ok %d\n", fw_S.n, fw_S.status[0], fw_S.status[1],
            h_case_ok);
    for (i = 0; i < FW_NY; i++) fprintf(f, "y%d %a\n", i, fw_S.y[i]);
    for (i = 0; i < 3; i++)
        fprintf(f, "rates %a %a %a %a\n", fw_R[0].omega[i], fw_R[0].vel[i], fw_R[1].omega[i],
                fw_R[1].vel[i]);
    for (i = 0; i < fw_S.n_events; i++)
        fprintf(f, "event %.17g %d %d\n", fw_S.events[i].time, fw_S.events[i].axis,
                fw_S.events[i].kind);
    fclose(f);
}

int main(int argc, char **argv)
{
    int steps = 0, calls = 3, dup_every = 0, restart_step = 0, restart_read = 1, k;
    double cgw[3], cgp[3], th1, th2;
    char mesh_name[64];
    FILE *mesh, *report;
    if (argc != 2) die("usage: harness CONFIG");
#if RP_HOST || RP_NODE
    setup_pipes();
#endif
    read_config(argv[1], &steps, &calls, &dup_every, &restart_step, &restart_read, cgw, cgp);
    open_loads();
    {
        char name[64];
        snprintf(name, sizeof(name), "collectives-%s%d.txt", FW_HARNESS_ROLE,
                 RP_HOST ? 0 : myid);
        h_collectives = fopen(name, "w");
        if (!h_collectives) die("cannot write the collectives file");
    }
    if (steps <= 0 || calls <= 0) die("steps and calls must be > 0");
    /* the mesh at t = 0: the stowed pose, reference points from the journal */
    {
        double RP[3][3], RW[3][3], P1[3], a1[3];
        fw_pose(FW_STOWED[0], FW_STOWED[1], RP, RW, P1, a1);
        memcpy(h_Rw, RW, sizeof(RW));
        memcpy(h_Rp, RP, sizeof(RP));
        memcpy(h_cw, cgw, sizeof(cgw));
        memcpy(h_cp, cgp, sizeof(cgp));
    }
    snprintf(mesh_name, sizeof(mesh_name), "mesh-%s%d.csv", FW_HARNESS_ROLE,
             RP_HOST ? 0 : myid);
    mesh = fopen(mesh_name, "w");
    if (!mesh) die("cannot write the mesh file");
    fprintf(mesh, "step,t,theta1,theta2,cg_wing_x,cg_wing_y,cg_wing_z\n");
    /* the face zones of the mesh: types from the config, -1 = the zone is not there */
    {
        Thread *zones[4] = {&h_wing, &h_plate, &h_inlet, &h_outlet};
        int i;
        for (i = 3; i >= 0; i--) {
            if (h_types[i] < 0) continue;
            zones[i]->type = h_types[i];
            zones[i]->next = h_domain.faces;
            h_domain.faces = zones[i];
        }
    }
    if (h_check_case)
        foldwing_check_case();
    h_step = 0;
    h_time = 0.0;
    h_valid = h_data_valid_init;
    foldwing_init(&h_domain);
    h_valid = 1;
    mesh_angles(&th1, &th2);
    fprintf(mesh, "0,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g\n", 0.0, th1, th2, h_cw[0], h_cw[1],
            h_cw[2]);
    if (h_report && (RP_HOST || RP_NODE)) die("report 1 is for the serial harness");
    report = h_report ? report_open() : NULL;
    for (k = 1; k <= steps; k++) {
        h_step = k;
        h_time = (double)k * h_dt;
        mesh_update(calls);
        mesh_angles(&th1, &th2);
        fprintf(mesh, "%d,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g\n", k, h_time, th1, th2,
                h_cw[0], h_cw[1], h_cw[2]);
        if (report) report_row(report, k, cgw, cgp);   /* the flow of step k */
        foldwing_step();
        if (dup_every > 0 && k % dup_every == 0)
            foldwing_step();
        if (k == restart_step && h_restart_format == 1) {
            char name[] = "restart-state.dat.h5";
            if (!RP_NODE) remove(name);
            foldwing_write_state_hdf(name);   /* every process calls the hooks */
            new_process();
            if (restart_read)
                foldwing_read_state_hdf(name);
        } else if (k == restart_step) {
            FILE *f = NULL;
            if (!RP_NODE) {
                f = fopen("restart-state.txt", "w");
                if (!f) die("cannot write the restart file");
            }
            foldwing_write_state(f);
            if (f) fclose(f);
            new_process();
            if (restart_read) {
                f = NULL;
                if (!RP_NODE) {
                    f = fopen("restart-state.txt", "r");
                    if (!f) die("cannot read the restart file");
                }
                foldwing_read_state(f);
                if (f) fclose(f);
            }
        }
    }
    fclose(mesh);
    fclose(h_collectives);
    if (report) fclose(report);
    write_final_state();
    return 0;
}
