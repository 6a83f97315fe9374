/* A DEM participant in C on the Plunge link, with no particles: every coupling step it
 * sends ε = 1, ∂ε/∂t = 0 and no momentum source (a balanced, empty ledger), and reads the
 * fluid's face velocities back. A fluid at rest must stay at rest; the program prints the
 * largest speed it was sent. Pairs with `fluid-node couple` (docs/external-codes.md).
 *
 * Build:  cc link-c/examples/empty_dem.c -I link-c/include -L target/release -lplunge_link -o empty_dem
 * Run:    ./empty_dem ENDPOINT RUN_ID STEPS INTERVAL SCHEME [NX NY NZ H]
 *         (connects to ENDPOINT; with NX NY NZ H, a fluid grid other than NX x NY x NZ
 *         cubic cells of H m from the origin is refused)
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include "plunge_link.h"

static int fail(const char *what, PlungeStatus s) {
    fprintf(stderr, "empty_dem: %s: status %d: %s\n", what, (int)s, plunge_last_error());
    return 1;
}

int main(int argc, char **argv) {
    if (argc < 6) {
        fprintf(stderr, "usage: %s ENDPOINT RUN_ID STEPS INTERVAL SCHEME\n", argv[0]);
        return 2;
    }
    uint64_t steps = strtoull(argv[3], NULL, 10);
    double interval = atof(argv[4]);
    PlungeOptions opt = {0};
    opt.role = PLUNGE_ROLE_DEM;
    opt.run_id = argv[2];
    opt.connect = argv[1];
    PlungeLink *link = NULL;
    PlungeStatus s = plunge_link_open(&opt, &link);
    if (s != PLUNGE_STATUS_OK) return fail("open", s);
    PlungeGrid expected = {{0, 0, 0}, {0.0, 0.0, 0.0}, {0.0, 0.0, 0.0}};
    if (argc >= 10) {
        for (int a = 0; a < 3; a++) {
            expected.cells[a] = (uint32_t)atoi(argv[6 + a]);
            expected.spacing[a] = atof(argv[9]);
        }
    }
    PlungeFluidInfo fluid;
    s = plunge_link_handshake_dem(link, interval, steps, argv[5], 1, 0, argc >= 10 ? &expected : NULL, &fluid);
    if (s != PLUNGE_STATUS_OK) {
        plunge_link_close(link);
        fail("handshake", s);
        return 3; /* docs/protocol.md: a participant refused at the handshake exits 3 */
    }
    size_t n[3] = {fluid.grid.cells[0], fluid.grid.cells[1], fluid.grid.cells[2]};
    size_t cells = n[0] * n[1] * n[2];
    size_t faces[3] = {(n[0] + 1) * n[1] * n[2], n[0] * (n[1] + 1) * n[2], n[0] * n[1] * (n[2] + 1)};
    double *ones = malloc(cells * sizeof(double)), *zeros = calloc(faces[0] + faces[1] + faces[2] + cells, sizeof(double));
    if (!ones || !zeros) return 1;
    for (size_t c = 0; c < cells; c++) ones[c] = 1.0;
    const char *src[3] = {"momentum_source_x", "momentum_source_y", "momentum_source_z"};
    const char *vel[3] = {"velocity_x", "velocity_y", "velocity_z"};
    PlungeLedger ledger = {0};
    double umax = 0.0;
    int code = 0;
    for (uint64_t k = 0; k < steps && code == 0; k++) {
        PlungeFrame *out = plunge_frame_new(k, interval * (double)k, interval), *in = NULL;
        plunge_frame_set(out, "void_fraction", ones, cells);
        plunge_frame_set(out, "void_fraction_rate", zeros, cells);
        for (int a = 0; a < 3; a++) plunge_frame_set(out, src[a], zeros, faces[a]);
        plunge_frame_set_ledger(out, &ledger);
        if ((s = plunge_link_send(link, out)) != PLUNGE_STATUS_OK) code = fail("send", s);
        if (code == 0 && (s = plunge_link_recv(link, &in)) != PLUNGE_STATUS_OK) code = fail("receive", s);
        for (int a = 0; a < 3 && code == 0; a++) {
            size_t m = 0;
            const double *u = plunge_frame_get(in, vel[a], &m);
            if (!u || m != faces[a]) { code = fail("velocity", PLUNGE_STATUS_ARGUMENT); break; }
            for (size_t f = 0; f < m; f++) umax = fmax(umax, fabs(u[f]));
        }
        plunge_frame_free(in);
        plunge_frame_free(out);
    }
    free(ones);
    free(zeros);
    if (code != 0) { plunge_link_abort(link, "the empty DEM participant stopped"); return code; }
    printf("grid %zu x %zu x %zu, density %g, largest fluid speed %.3e m/s\n", n[0], n[1], n[2], fluid.density, umax);
    s = plunge_link_finish(link, steps);
    return s == PLUNGE_STATUS_OK ? 0 : fail("finish", s);
}
