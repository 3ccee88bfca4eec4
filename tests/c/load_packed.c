/* Loads a packed-system FMU's library into a plain C process, runs it a
 * little, frees it and unloads it, CYCLES times, and prints the resident
 * memory after the first and after the last cycle, in KiB.
 *
 * usage: load_packed LIBRARY GUID RESOURCE_URI CYCLES */

#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <unistd.h>

typedef struct {
    void (*logger)(void *, const char *, int, const char *, const char *, ...);
    void *(*allocateMemory)(size_t, size_t);
    void (*freeMemory)(void *);
    void (*stepFinished)(void *, int);
    void *componentEnvironment;
} Callbacks;

static void logger(void *env, const char *instance, int status, const char *category, const char *fmt, ...) {
    (void)env; (void)instance; (void)category;
    if (status >= 3) {
        va_list args;
        va_start(args, fmt);
        vfprintf(stderr, fmt, args);
        va_end(args);
        fputc('\n', stderr);
    }
}

static long resident_kib(void) {
    long pages = 0, resident = 0;
    FILE *f = fopen("/proc/self/statm", "r");
    if (!f || fscanf(f, "%ld %ld", &pages, &resident) != 2) return -1;
    fclose(f);
    return resident * (sysconf(_SC_PAGESIZE) / 1024);
}

int main(int argc, char **argv) {
    if (argc != 5) return 2;
    int cycles = atoi(argv[4]);
    Callbacks callbacks = {logger, calloc, free, NULL, NULL};
    long first = 0;
    for (int k = 0; k < cycles; k++) {
        void *lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
        if (!lib) { fprintf(stderr, "%s\n", dlerror()); return 1; }
        void *(*instantiate)(const char *, int, const char *, const char *, const Callbacks *, int, int) = dlsym(lib, "fmi2Instantiate");
        int (*setup)(void *, int, double, double, int, double) = dlsym(lib, "fmi2SetupExperiment");
        int (*enter)(void *) = dlsym(lib, "fmi2EnterInitializationMode");
        int (*exit_init)(void *) = dlsym(lib, "fmi2ExitInitializationMode");
        int (*step)(void *, double, double, int) = dlsym(lib, "fmi2DoStep");
        void (*free_instance)(void *) = dlsym(lib, "fmi2FreeInstance");
        void *c = instantiate("packed", 1, argv[2], argv[3], &callbacks, 0, 0);
        if (!c) { fprintf(stderr, "instantiate failed in cycle %d\n", k); return 1; }
        if (setup(c, 0, 0, 0, 0, 0) || enter(c) || exit_init(c)) return 1;
        for (int s = 0; s < 50; s++)
            if (step(c, s * 2e-4, 2e-4, 1)) { fprintf(stderr, "step %d failed\n", s); return 1; }
        free_instance(c);
        dlclose(lib);
        if (k == 0) first = resident_kib();
    }
    printf("%ld %ld\n", first, resident_kib());
    return 0;
}
