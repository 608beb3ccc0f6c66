/* Bare C driver of a network of co-simulation FMUs for bench/contenders.py: the floor a
 * master cannot beat on the same schedule.
 *
 * Reads a plan written by contenders.py from the master's resolved schedule (the same
 * get/set operations in the same order, the same value references and start values), then
 * per communication point: the operations (outputs into a value vector, inputs from it
 * times their gain), the recorded outputs read into a row that is copied into a result
 * array, and fmi2DoStep of every component, on a grid t = k*h. Best of 3 runs; prints the
 * seconds of the loop, then the last recorded row.
 *
 *   net_loop PLANFILE
 * PLANFILE (whitespace-separated):
 *   NCOMP, then per component: LIB GUID URI NSTART (VR VALUE)*
 *   NOPS, then per operation: G COMP NVR VR* SLOT | S COMP NVR VR* IDX* GAIN*
 *   NREC, then per group: COMP NVR VR*
 *   NV N H EVERY (the recorded outputs are read at every EVERY-th point and the last)
 */
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

typedef void *(*f_inst)(const char *, int, const char *, const char *, const void *, int, int);
typedef int (*f_setup)(void *, int, double, double, int, double);
typedef int (*f_comp)(void *);
typedef void (*f_free)(void *);
typedef int (*f_real)(void *, const unsigned *, size_t, double *);
typedef int (*f_step)(void *, double, double, int);

typedef struct {
    void (*logger)(void *, const char *, int, const char *, const char *, ...);
    void *(*alloc)(size_t, size_t);
    void (*freemem)(void *);
    void *step_finished, *env;
} Callbacks;

typedef struct {
    void *lib, *c;
    char guid[256], uri[4096];
    int nstart;
    unsigned *svr;
    double *sval;
    f_step step;
    f_real get, set;
} Comp;

typedef struct {
    int set, comp, n, slot;
    unsigned *vr;
    int *idx;
    double *gain, *buf;
} Op;

typedef struct {
    int comp, n;
    unsigned *vr;
} Rec;

static void logger(void *env, const char *name, int status, const char *cat, const char *msg, ...) {
    (void)env; (void)name; (void)cat;
    if (status > 1) fprintf(stderr, "FMU: %s\n", msg);
}

static double now(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

static void *sym(void *lib, const char *name) {
    void *f = dlsym(lib, name);
    if (!f) { fprintf(stderr, "missing %s\n", name); exit(2); }
    return f;
}

static void need(int ok) {
    if (!ok) { fprintf(stderr, "bad plan file\n"); exit(2); }
}

int main(int argc, char **argv) {
    FILE *f;
    int nc, no, nr, nv, i, j, r, ncol = 0;
    long n, k, every;
    double h, best = 1e30, *V, *row, *data;
    Comp *cs;
    Op *ops;
    Rec *recs;
    Callbacks cb = {logger, calloc, free, NULL, NULL};
    char lib[4096], kind[4];
    if (argc != 2 || !(f = fopen(argv[1], "r"))) {
        fprintf(stderr, "usage: %s PLANFILE\n", argv[0]);
        return 2;
    }
    need(fscanf(f, "%d", &nc) == 1);
    cs = calloc(nc, sizeof *cs);
    for (i = 0; i < nc; i++) {
        Comp *c = &cs[i];
        need(fscanf(f, "%4095s %255s %4095s %d", lib, c->guid, c->uri, &c->nstart) == 4);
        c->lib = dlopen(lib, RTLD_NOW | RTLD_LOCAL);
        if (!c->lib) { fprintf(stderr, "%s\n", dlerror()); return 2; }
        c->svr = calloc(c->nstart + 1, sizeof *c->svr);
        c->sval = calloc(c->nstart + 1, sizeof *c->sval);
        for (j = 0; j < c->nstart; j++) need(fscanf(f, "%u %lf", &c->svr[j], &c->sval[j]) == 2);
        c->step = (f_step)sym(c->lib, "fmi2DoStep");
        c->get = (f_real)sym(c->lib, "fmi2GetReal");
        c->set = (f_real)sym(c->lib, "fmi2SetReal");
    }
    need(fscanf(f, "%d", &no) == 1);
    ops = calloc(no + 1, sizeof *ops);
    for (i = 0; i < no; i++) {
        Op *o = &ops[i];
        need(fscanf(f, "%3s %d %d", kind, &o->comp, &o->n) == 3);
        o->set = kind[0] == 'S';
        o->vr = calloc(o->n, sizeof *o->vr);
        for (j = 0; j < o->n; j++) need(fscanf(f, "%u", &o->vr[j]) == 1);
        if (!o->set) { need(fscanf(f, "%d", &o->slot) == 1); continue; }
        o->idx = calloc(o->n, sizeof *o->idx);
        o->gain = calloc(o->n, sizeof *o->gain);
        o->buf = calloc(o->n, sizeof *o->buf);
        for (j = 0; j < o->n; j++) need(fscanf(f, "%d", &o->idx[j]) == 1);
        for (j = 0; j < o->n; j++) need(fscanf(f, "%lf", &o->gain[j]) == 1);
    }
    need(fscanf(f, "%d", &nr) == 1);
    recs = calloc(nr + 1, sizeof *recs);
    for (i = 0; i < nr; i++) {
        need(fscanf(f, "%d %d", &recs[i].comp, &recs[i].n) == 2);
        recs[i].vr = calloc(recs[i].n, sizeof(unsigned));
        for (j = 0; j < recs[i].n; j++) need(fscanf(f, "%u", &recs[i].vr[j]) == 1);
        ncol += recs[i].n;
    }
    need(fscanf(f, "%d %ld %lf %ld", &nv, &n, &h, &every) == 4 && every > 0);
    fclose(f);
    V = calloc(nv + 1, sizeof *V);
    row = calloc(ncol + 1, sizeof *row);
    data = malloc(sizeof(double) * (size_t)(ncol + 1) * (size_t)(n / every + 2));
    for (r = 0; r < 3; r++) {
        double t0, dt;
        for (i = 0; i < nc; i++) {
            Comp *c = &cs[i];
            c->c = ((f_inst)sym(c->lib, "fmi2Instantiate"))("bench", 1, c->guid, c->uri, &cb, 0, 0);
            if (!c->c) { fprintf(stderr, "instantiate failed\n"); return 2; }
            ((f_setup)sym(c->lib, "fmi2SetupExperiment"))(c->c, 0, 0.0, 0.0, 1, n * h);
            for (j = 0; j < c->nstart; j++) c->set(c->c, &c->svr[j], 1, &c->sval[j]);
            ((f_comp)sym(c->lib, "fmi2EnterInitializationMode"))(c->c);
            ((f_comp)sym(c->lib, "fmi2ExitInitializationMode"))(c->c);
        }
        t0 = now();
        for (k = 0; k <= n; k++) {
            double tk = k * h, tn = (k + 1) * h, *p = row;
            for (i = 0; i < no; i++) {
                Op *o = &ops[i];
                Comp *c = &cs[o->comp];
                if (!o->set) {
                    if (c->get(c->c, o->vr, o->n, V + o->slot) > 1) goto failed;
                    continue;
                }
                for (j = 0; j < o->n; j++) o->buf[j] = V[o->idx[j]] * o->gain[j];
                if (c->set(c->c, o->vr, o->n, o->buf) > 1) goto failed;
            }
            if (k % every == 0 || k == n) {
                for (i = 0; i < nr; i++) {
                    Comp *c = &cs[recs[i].comp];
                    if (c->get(c->c, recs[i].vr, recs[i].n, p) > 1) goto failed;
                    p += recs[i].n;
                }
                memcpy(data + (k / every) * ncol, row, sizeof(double) * ncol);
            }
            if (k == n) break;
            for (i = 0; i < nc; i++)
                if (cs[i].step(cs[i].c, tk, tn - tk, 1) > 1) { fprintf(stderr, "doStep failed\n"); return 1; }
        }
        dt = now() - t0;
        if (dt < best) best = dt;
        for (i = 0; i < nc; i++) ((f_free)sym(cs[i].lib, "fmi2FreeInstance"))(cs[i].c);
    }
    printf("%.9f", best);
    for (j = 0; j < ncol; j++) printf(" %.17g", data[(n / every + (n % every != 0)) * ncol + j]);
    printf("\n");
    return 0;
failed:
    fprintf(stderr, "fmi2GetReal/fmi2SetReal failed\n");
    return 1;
}
