/* Bare co-simulation driver for bench/kernel_speed.py: the floor a master cannot beat.
 *
 * Loads an unpacked FMU's binary, instantiates it for co-simulation, sets start values,
 * initialises, then times N calls of fmi2DoStep on a fixed grid (t = k*h as a difference of
 * grid times, like the master): the bare loop, and the loop that also reads the recorded
 * outputs after every step (what the master records), best of 3 alternating runs each.
 * Prints both times in seconds.
 *
 *   dostep_loop LIB GUID RESOURCE_URI N H "vr=value,..." "vr,vr,..."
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

static double run(void *lib, const char *guid, const char *uri, long n, double h,
                  const char *starts, unsigned *outs, size_t nout, int read) {
    Callbacks cb = {logger, calloc, free, NULL, NULL};
    void *c = ((f_inst)sym(lib, "fmi2Instantiate"))("bench", 1, guid, uri, &cb, 0, 0);
    f_step step = (f_step)sym(lib, "fmi2DoStep");
    f_real get = (f_real)sym(lib, "fmi2GetReal"), set = (f_real)sym(lib, "fmi2SetReal");
    double buf[64], t0, t;
    char *s, *tok, *save;
    long k;
    if (!c) { fprintf(stderr, "instantiate failed\n"); exit(2); }
    ((f_setup)sym(lib, "fmi2SetupExperiment"))(c, 0, 0.0, 0.0, 1, n * h);
    s = strdup(starts);
    for (tok = strtok_r(s, ",", &save); tok; tok = strtok_r(NULL, ",", &save)) {
        unsigned vr;
        double v;
        if (sscanf(tok, "%u=%lf", &vr, &v) == 2) set(c, &vr, 1, &v);
    }
    free(s);
    ((f_comp)sym(lib, "fmi2EnterInitializationMode"))(c);
    ((f_comp)sym(lib, "fmi2ExitInitializationMode"))(c);
    t0 = now();
    for (k = 0; k < n; k++) {
        double tk = k * h, tn = (k + 1) * h;
        if (step(c, tk, tn - tk, 1) > 1) { fprintf(stderr, "doStep failed\n"); exit(1); }
        if (read) get(c, outs, nout, buf);
    }
    t = now() - t0;
    ((f_free)sym(lib, "fmi2FreeInstance"))(c);
    return t;
}

int main(int argc, char **argv) {
    void *lib;
    unsigned outs[64];
    size_t nout = 0;
    char *s, *tok, *save;
    long n;
    double h;
    if (argc != 8) {
        fprintf(stderr, "usage: %s LIB GUID URI N H STARTS OUTPUTS\n", argv[0]);
        return 2;
    }
    lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!lib) { fprintf(stderr, "%s\n", dlerror()); return 2; }
    n = atol(argv[4]);
    h = atof(argv[5]);
    s = strdup(argv[7]);
    for (tok = strtok_r(s, ",", &save); tok && nout < 64; tok = strtok_r(NULL, ",", &save))
        outs[nout++] = (unsigned)atoi(tok);
    free(s);
    {   /* best of 3 of each, alternating (the first run in a new process pays cold caches) */
        double bare = 1e30, read = 1e30, x;
        int r;
        for (r = 0; r < 3; r++) {
            x = run(lib, argv[2], argv[3], n, h, argv[6], outs, nout, 0);
            if (x < bare) bare = x;
            x = run(lib, argv[2], argv[3], n, h, argv[6], outs, nout, 1);
            if (x < read) read = x;
        }
        printf("%.9f %.9f\n", bare, read);
    }
    return 0;
}
