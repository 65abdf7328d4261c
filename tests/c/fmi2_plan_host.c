/* A small FMI 2.0 co-simulation host, one C source for two platforms: built with gcc it loads
 * the FMUs' linux64 .so (dlopen), built with mingw-w64 the win64 .dll (LoadLibrary, run under
 * wine). tests/python/test_fmu_windows.py runs the same plan through both and compares the
 * transcripts byte for byte, so the two binaries are checked against each other bit for bit.
 *
 * The plan comes on stdin, one command per line; each prints one line (numbers as C99 hex
 * floats, %a, exact):
 *
 *   load NAME LIBRARY GUID RESOURCE_URI  fmi2Instantiate (co-simulation); "load NAME ok|null"
 *   set NAME VR VALUE                    fmi2SetReal (VALUE read by strtod: nan, inf, hex)
 *   get NAME VR                          fmi2GetReal
 *   init NAME START                      fmi2SetupExperiment, Enter- and ExitInitializationMode
 *   step NAME T DT                       fmi2DoStep
 *   connect FROM VR TO VR                before every `run` step: TO's input = FROM's output
 *   record NAME VR                       a column of `run`
 *   run DT STEPS                         STEPS communication steps of every instance (Jacobi:
 *                                        all connections, then every instance steps); prints
 *                                        the recorded values after each step
 *   terminate NAME / free NAME
 *
 * Statuses are printed as numbers (fmi2OK 0 ... fmi2Error 3, fmi2Fatal 4); the FMU's log goes to
 * stderr. Test code: no FMU here is trusted to behave.
 */
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifdef _WIN32
#include <windows.h>
typedef HMODULE Library;
static Library open_library(const char *path) { return LoadLibraryA(path); }
static void *symbol(Library l, const char *name) { return (void *)GetProcAddress(l, name); }
#else
#include <dlfcn.h>
typedef void *Library;
static Library open_library(const char *path) { return dlopen(path, RTLD_NOW | RTLD_LOCAL); }
static void *symbol(Library l, const char *name) { return dlsym(l, name); }
#endif

typedef void *Component;
typedef unsigned int ValueReference;
typedef int Status;
typedef void (*Logger)(void *, const char *, Status, const char *, const char *, ...);
typedef struct {
    Logger logger;
    void *(*allocate)(size_t, size_t);
    void (*release)(void *);
    void *step_finished;
    void *environment;
} Callbacks;

typedef Component (*Instantiate)(const char *, int, const char *, const char *, const Callbacks *, int, int);
typedef Status (*SetupExperiment)(Component, int, double, double, int, double);
typedef Status (*Plain)(Component);
typedef Status (*Reals)(Component, const ValueReference *, size_t, double *);
typedef Status (*DoStep)(Component, double, double, int);
typedef void (*FreeInstance)(Component);

typedef struct {
    char name[512];
    Component c;
    SetupExperiment setup;
    Plain enter, exit_init, terminate;
    Reals set, get;
    DoStep step;
    FreeInstance release;
    double t;
} Instance;

#define MAX 16
static Instance instances[MAX];
static int n_instances;
static struct { int from; ValueReference from_vr; int to; ValueReference to_vr; } links[MAX];
static int n_links;
static struct { int of; ValueReference vr; } columns[MAX];
static int n_columns;

static void logger(void *env, const char *name, Status s, const char *category, const char *message, ...) {
    va_list args;
    (void)env;
    fprintf(stderr, "[%s %d %s] ", name ? name : "?", s, category ? category : "?");
    va_start(args, message);
    vfprintf(stderr, message, args);
    va_end(args);
    fputc('\n', stderr);
}

static const Callbacks callbacks = {logger, calloc, free, NULL, NULL};

static void room(int used) {
    if (used >= MAX) {
        fprintf(stderr, "plan: more than %d instances, connections or columns\n", MAX);
        exit(2);
    }
}

static int find(const char *name) {
    for (int i = 0; i < n_instances; i++)
        if (instances[i].c && strcmp(instances[i].name, name) == 0) return i;
    fprintf(stderr, "plan: no live instance %s\n", name);
    exit(2);
}

static void *need(Library l, const char *name) {
    void *f = symbol(l, name);
    if (!f) {
        fprintf(stderr, "plan: the library has no %s\n", name);
        exit(2);
    }
    return f;
}

static void load(const char *name, const char *path, const char *guid, const char *uri) {
    room(n_instances);
    Library l = open_library(path);
    Instance *in = &instances[n_instances];
    if (!l) {
        fprintf(stderr, "plan: cannot load %s\n", path);
        exit(2);
    }
    snprintf(in->name, sizeof in->name, "%s", name);
    in->setup = (SetupExperiment)need(l, "fmi2SetupExperiment");
    in->enter = (Plain)need(l, "fmi2EnterInitializationMode");
    in->exit_init = (Plain)need(l, "fmi2ExitInitializationMode");
    in->terminate = (Plain)need(l, "fmi2Terminate");
    in->set = (Reals)need(l, "fmi2SetReal");
    in->get = (Reals)need(l, "fmi2GetReal");
    in->step = (DoStep)need(l, "fmi2DoStep");
    in->release = (FreeInstance)need(l, "fmi2FreeInstance");
    in->c = ((Instantiate)need(l, "fmi2Instantiate"))(name, 1 /* fmi2CoSimulation */, guid, uri, &callbacks, 0, 1);
    printf("load %s %s\n", name, in->c ? "ok" : "null");
    if (in->c) n_instances++;
}

static void run(double dt, long steps) {
    for (long k = 0; k < steps; k++) {
        double values[MAX] = {0};
        for (int i = 0; i < n_links; i++) {
            Instance *from = &instances[links[i].from];
            Status s = from->get(from->c, &links[i].from_vr, 1, &values[i]);
            if (s != 0) printf("get %s %u status %d at %a\n", from->name, links[i].from_vr, s, from->t);
        }
        for (int i = 0; i < n_links; i++) {
            Instance *to = &instances[links[i].to];
            Status s = to->set(to->c, &links[i].to_vr, 1, &values[i]);
            if (s != 0) printf("set %s %u status %d at %a\n", to->name, links[i].to_vr, s, to->t);
        }
        for (int i = 0; i < n_instances; i++) {
            Status s = instances[i].step(instances[i].c, instances[i].t, dt, 1);
            if (s != 0) printf("step %s status %d at %a\n", instances[i].name, s, instances[i].t);
            instances[i].t += dt;
        }
        for (int i = 0; i < n_columns; i++) {
            double v = 0.0;
            instances[columns[i].of].get(instances[columns[i].of].c, &columns[i].vr, 1, &v);
            printf(i ? " %a" : "%a", v);
        }
        printf("\n");
    }
}

int main(void) {
    char line[4096], a[512], b[2048], c[512], d[2048];
    setvbuf(stdout, NULL, _IOFBF, 1 << 16);
    while (fgets(line, sizeof line, stdin)) {
        char command[32];
        if (sscanf(line, "%31s", command) != 1) continue;
        if (strcmp(command, "load") == 0 && sscanf(line, "%*s %511s %2047s %511s %2047s", a, b, c, d) == 4) {
            load(a, b, c, d);
        } else if (strcmp(command, "set") == 0 && sscanf(line, "%*s %511s %511s %2047s", a, c, d) == 3) {
            Instance *in = &instances[find(a)];
            ValueReference vr = (ValueReference)strtoul(c, NULL, 10);
            double v = strtod(d, NULL);
            printf("set %s %u %d\n", a, vr, in->set(in->c, &vr, 1, &v));
        } else if (strcmp(command, "get") == 0 && sscanf(line, "%*s %511s %511s", a, c) == 2) {
            Instance *in = &instances[find(a)];
            ValueReference vr = (ValueReference)strtoul(c, NULL, 10);
            double v = 0.0;
            Status s = in->get(in->c, &vr, 1, &v);
            printf("get %s %u %d %a\n", a, vr, s, v);
        } else if (strcmp(command, "init") == 0 && sscanf(line, "%*s %511s %511s", a, c) == 2) {
            Instance *in = &instances[find(a)];
            in->t = strtod(c, NULL);
            Status s1 = in->setup(in->c, 0, 0.0, in->t, 0, 0.0);
            Status s2 = in->enter(in->c);
            Status s3 = in->exit_init(in->c);
            printf("init %s %d %d %d\n", a, s1, s2, s3);
        } else if (strcmp(command, "step") == 0 && sscanf(line, "%*s %511s %511s %2047s", a, c, d) == 3) {
            Instance *in = &instances[find(a)];
            printf("step %s %d\n", a, in->step(in->c, strtod(c, NULL), strtod(d, NULL), 1));
        } else if (strcmp(command, "connect") == 0 && sscanf(line, "%*s %511s %511s %2047s %511s", a, c, b, d) == 4) {
            room(n_links);
            links[n_links].from = find(a);
            links[n_links].from_vr = (ValueReference)strtoul(c, NULL, 10);
            links[n_links].to = find(b);
            links[n_links].to_vr = (ValueReference)strtoul(d, NULL, 10);
            n_links++;
        } else if (strcmp(command, "record") == 0 && sscanf(line, "%*s %511s %511s", a, c) == 2) {
            room(n_columns);
            columns[n_columns].of = find(a);
            columns[n_columns].vr = (ValueReference)strtoul(c, NULL, 10);
            n_columns++;
        } else if (strcmp(command, "run") == 0 && sscanf(line, "%*s %511s %511s", c, d) == 2) {
            run(strtod(c, NULL), strtol(d, NULL, 10));
        } else if (strcmp(command, "terminate") == 0 && sscanf(line, "%*s %511s", a) == 1) {
            Instance *in = &instances[find(a)];
            printf("terminate %s %d\n", a, in->terminate(in->c));
        } else if (strcmp(command, "free") == 0 && sscanf(line, "%*s %511s", a) == 1) {
            Instance *in = &instances[find(a)];
            in->release(in->c);
            in->c = NULL; /* no later command reaches a freed instance */
            printf("free %s\n", a);
        } else {
            fprintf(stderr, "plan: cannot read: %s", line);
            return 2;
        }
    }
    return 0;
}
