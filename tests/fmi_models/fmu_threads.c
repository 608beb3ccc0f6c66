/* fmu_threads.c - instantiates one FMU binary (Co-Simulation) from many threads at once, the
 * way a multi-threaded master such as fmucontainer's container does, for the thread-safety
 * test (tests/test_fmi_threads.py) and for helgrind/memcheck: every thread waits at a
 * barrier, then instantiates, initialises, takes `steps` steps of `h` and reads the first
 * `n_real` Real variables; repeated `rounds` times. It prints one line per thread and round
 * with the values (%.17g), so that the caller can compare them with a one-thread run.
 *
 * usage: fmu_threads <binary.so> <guid> <resource-uri|-> <n_real> <h> <steps> <threads> <rounds>
 *                    [<vr>=<value> ...]   (Real values set before initialisation)
 * exit: 0 every call fmi2OK; 3 a call failed (named on stderr); 1/2 bad usage or library.
 */
#include <dlfcn.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>

#include "fmi2Functions.h"

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status st,
                   fmi2String cat, fmi2String msg, ...) {
    (void)env;
    (void)cat;
    (void)msg;
    if (st != fmi2OK) fprintf(stderr, "[%s %d] %s\n", name, (int)st, msg);
}

typedef struct {
    fmi2InstantiateTYPE *inst;
    fmi2FreeInstanceTYPE *free_inst;
    fmi2SetupExperimentTYPE *setup;
    fmi2EnterInitializationModeTYPE *enter;
    fmi2ExitInitializationModeTYPE *leave;
    fmi2DoStepTYPE *step;
    fmi2GetRealTYPE *get;
    fmi2SetRealTYPE *set;
    int nset;
    fmi2ValueReference set_vr[16];
    double set_value[16];
    const char *guid, *resources;
    int nreal, steps;
    double h;
    pthread_barrier_t *barrier;
} Api;

typedef struct {
    const Api *api;
    int id, failed;
    double *values;  /* n_real */
} Job;

#define OKAY(call) do { if ((call) != fmi2OK) { fprintf(stderr, "thread %d: failed: %s\n", \
    j->id, #call); j->failed = 1; goto done; } } while (0)

static void *work(void *arg) {
    Job *j = (Job *)arg;
    const Api *a = j->api;
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    fmi2ValueReference *vr = malloc(sizeof(fmi2ValueReference) * (a->nreal + 1));
    char name[32];
    fmi2Component c = NULL;
    int i;
    for (i = 0; i < a->nreal; i++) vr[i] = (fmi2ValueReference)i;
    snprintf(name, sizeof name, "thread%d", j->id);
    pthread_barrier_wait(a->barrier);          /* every thread instantiates at once */
    c = a->inst(name, fmi2CoSimulation, a->guid, a->resources, &cb, fmi2False, fmi2False);
    if (!c) {
        fprintf(stderr, "thread %d: fmi2Instantiate returned NULL\n", j->id);
        j->failed = 1;
        goto done;
    }
    OKAY(a->setup(c, fmi2False, 0.0, 0.0, fmi2False, 0.0));
    if (a->nset) OKAY(a->set(c, a->set_vr, (size_t)a->nset, a->set_value));
    OKAY(a->enter(c));
    OKAY(a->leave(c));
    for (i = 0; i < a->steps; i++) OKAY(a->step(c, i * a->h, a->h, fmi2True));
    OKAY(a->get(c, vr, (size_t)a->nreal, j->values));
done:
    if (c) a->free_inst(c);
    free(vr);
    return NULL;
}

#define LOAD(field, sym) api.field = (sym##TYPE *)dlsym(lib, #sym); \
    if (!api.field) { fprintf(stderr, "missing %s\n", #sym); return 2; }

int main(int argc, char **argv) {
    Api api;
    void *lib;
    int nthreads, rounds, r, t, i, failed = 0;
    pthread_barrier_t barrier;
    if (argc < 9 || argc > 9 + 16) {
        fprintf(stderr, "usage: fmu_threads so guid resources n_real h steps threads rounds\n");
        return 1;
    }
    lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        fprintf(stderr, "dlopen: %s\n", dlerror());
        return 2;
    }
    LOAD(inst, fmi2Instantiate) LOAD(free_inst, fmi2FreeInstance)
    LOAD(setup, fmi2SetupExperiment) LOAD(enter, fmi2EnterInitializationMode)
    LOAD(leave, fmi2ExitInitializationMode) LOAD(step, fmi2DoStep) LOAD(get, fmi2GetReal)
    LOAD(set, fmi2SetReal)
    api.guid = argv[2];
    api.resources = argv[3][0] == '-' ? NULL : argv[3];
    api.nreal = atoi(argv[4]);
    api.h = atof(argv[5]);
    api.steps = atoi(argv[6]);
    nthreads = atoi(argv[7]);
    rounds = atoi(argv[8]);
    api.nset = argc - 9;
    for (i = 0; i < api.nset; i++) {
        char *eq;
        api.set_vr[i] = (fmi2ValueReference)strtoul(argv[9 + i], &eq, 10);
        if (*eq != '=') return 1;
        api.set_value[i] = atof(eq + 1);
    }
    if (nthreads < 1 || rounds < 1 || api.nreal < 1) return 1;
    api.barrier = &barrier;
    for (r = 0; r < rounds; r++) {
        pthread_t *th = malloc(sizeof(pthread_t) * nthreads);
        Job *jobs = calloc((size_t)nthreads, sizeof(Job));
        pthread_barrier_init(&barrier, NULL, (unsigned)nthreads);
        for (t = 0; t < nthreads; t++) {
            jobs[t].api = &api;
            jobs[t].id = t;
            jobs[t].values = calloc((size_t)api.nreal, sizeof(double));
            pthread_create(&th[t], NULL, work, &jobs[t]);
        }
        for (t = 0; t < nthreads; t++) pthread_join(th[t], NULL);
        pthread_barrier_destroy(&barrier);
        for (t = 0; t < nthreads; t++) {
            failed |= jobs[t].failed;
            printf("%d %d", r, t);
            for (i = 0; i < api.nreal; i++) printf(" %.17g", jobs[t].values[i]);
            printf("\n");
            free(jobs[t].values);
        }
        free(jobs);
        free(th);
    }
    dlclose(lib);
    return failed ? 3 : 0;
}
