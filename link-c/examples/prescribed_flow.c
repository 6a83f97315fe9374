/* A fluid participant in C on the Plunge link: a prescribed, uniform flow (still water by
 * default) on the grid the DEM scene expects. Every coupling step it takes the DEM node's
 * frame (void fraction, momentum source, ledger) and answers with face velocities
 * (0, 0, W) everywhere; the particles' momentum source is read but not acted on, as a
 * prescribed flow does not feel the particles. Pairs with `dem-node couple` (docs/external-codes.md).
 *
 * Build:  cc link-c/examples/prescribed_flow.c -I link-c/include -L target/release -lplunge_link -o prescribed_flow
 * Run:    ./prescribed_flow listen|connect ENDPOINT RUN_ID NX NY NZ H OX OY OZ RHO NU [W]
 *         cubic cells of H m from (OX, OY, OZ), fluid density RHO (kg/m3) and kinematic
 *         viscosity NU (m2/s), upward speed W (m/s, default 0); it listens on (or connects
 *         to) ENDPOINT, the DEM node takes the other end with the same run id.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "plunge_link.h"

static int fail(const char *what, PlungeStatus s) {
    fprintf(stderr, "prescribed_flow: %s: status %d: %s\n", what, (int)s, plunge_last_error());
    return 1;
}

int main(int argc, char **argv) {
    if (argc < 13 || (strcmp(argv[1], "listen") != 0 && strcmp(argv[1], "connect") != 0)) {
        fprintf(stderr, "usage: %s listen|connect ENDPOINT RUN_ID NX NY NZ H OX OY OZ RHO NU [W]\n", argv[0]);
        return 2;
    }
    int listen = strcmp(argv[1], "listen") == 0;
    argv++; /* the rest as before: ENDPOINT is argv[1] */
    argc--;
    PlungeGrid grid = {
        .cells = {(uint32_t)atoi(argv[3]), (uint32_t)atoi(argv[4]), (uint32_t)atoi(argv[5])},
        .origin = {atof(argv[7]), atof(argv[8]), atof(argv[9])},
    };
    double h = atof(argv[6]);
    double rho = atof(argv[10]), nu = atof(argv[11]);
    double w = argc > 12 ? atof(argv[12]) : 0.0;
    for (int a = 0; a < 3; a++) grid.spacing[a] = h;
    const char *boundaries[6] = {"slip", "slip", "slip", "slip", "inflow", "outflow"};

    PlungeOptions opt = {0};
    opt.role = PLUNGE_ROLE_FLUID;
    opt.run_id = argv[2];
    if (listen)
        opt.listen = argv[1];
    else
        opt.connect = argv[1];
    PlungeLink *link = NULL;
    PlungeStatus s = plunge_link_open(&opt, &link);
    if (s != PLUNGE_STATUS_OK) return fail("open", s);

    PlungeRunInfo run;
    s = plunge_link_handshake_fluid(link, &grid, boundaries, rho, nu, 0, &run);
    if (s != PLUNGE_STATUS_OK) {
        plunge_link_close(link);
        fail("handshake", s);
        return 3; /* docs/protocol.md: a participant refused at the handshake exits 3 */
    }
    printf("%s: %llu steps of %g s, %s scheme\n", plunge_version(),
           (unsigned long long)run.steps, run.interval, run.parallel ? "parallel" : "serial");

    size_t nx = grid.cells[0], ny = grid.cells[1], nz = grid.cells[2];
    size_t faces[3] = {(nx + 1) * ny * nz, nx * (ny + 1) * nz, nx * ny * (nz + 1)};
    double *u[3];
    for (int a = 0; a < 3; a++) {
        u[a] = calloc(faces[a], sizeof(double));
        if (!u[a]) return 1;
    }
    for (size_t f = 0; f < faces[2]; f++) u[2][f] = w;
    const char *names[3] = {"velocity_x", "velocity_y", "velocity_z"};
    PlungeLedger last = {0};
    int code = 0;
    for (uint64_t k = run.first_step; k < run.steps && code == 0; k++) {
        /* The time of the frame's state: parallel, the fluid sends before it advances
         * (t_k); serial, after it advanced the interval (t_k+1). */
        double t = run.interval * (double)(run.parallel ? k : k + 1);
        PlungeFrame *in = NULL, *out = plunge_frame_new(k, t, run.interval);
        for (int a = 0; a < 3; a++)
            if ((s = plunge_frame_set(out, names[a], u[a], faces[a])) != PLUNGE_STATUS_OK) code = fail("set", s);
        /* Parallel: frame k goes out before the DEM's frame k is read; serial: after. */
        if (code == 0 && run.parallel && (s = plunge_link_send(link, out)) != PLUNGE_STATUS_OK) code = fail("send", s);
        if (code == 0 && (s = plunge_link_recv(link, &in)) != PLUNGE_STATUS_OK) code = fail("receive", s);
        if (code == 0) {
            size_t n = 0;
            const double *eps = plunge_frame_get(in, "void_fraction", &n);
            if (!eps || n != nx * ny * nz) code = fail("void_fraction", PLUNGE_STATUS_ARGUMENT);
            plunge_frame_ledger(in, &last);
        }
        if (code == 0 && !run.parallel && (s = plunge_link_send(link, out)) != PLUNGE_STATUS_OK) code = fail("send", s);
        plunge_frame_free(in);
        plunge_frame_free(out);
    }
    for (int a = 0; a < 3; a++) free(u[a]);
    if (code != 0) {
        plunge_link_abort(link, "the prescribed-flow participant stopped");
        return code;
    }
    printf("last ledger: particle volume %.6e m3, drag on the particles (%.4e, %.4e, %.4e) N\n",
           last.particle_volume, last.drag_on_particles[0], last.drag_on_particles[1],
           last.drag_on_particles[2]);
    s = plunge_link_finish(link, run.steps);
    return s == PLUNGE_STATUS_OK ? 0 : fail("finish", s);
}
