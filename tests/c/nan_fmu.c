/* A third-party-style FMU for the master's tests, written without our
 * framework: one Real output y (value reference 1) that is NaN, with
 * fmi2OK, from the NAN_AFTER-th doStep on. Every other function succeeds
 * and does nothing. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#ifndef NAN_AFTER
#define NAN_AFTER 30
#endif

typedef struct { int steps; } Instance;

const char *fmi2GetTypesPlatform(void) { return "default"; }
const char *fmi2GetVersion(void) { return "2.0"; }
void *fmi2Instantiate() { return calloc(1, sizeof(Instance)); }
void fmi2FreeInstance(void *c) { free(c); }
int fmi2DoStep(void *c) { ((Instance *)c)->steps++; return 0; }
int fmi2GetReal(void *c, const unsigned *vr, size_t n, double *value) {
    for (size_t k = 0; k < n; k++)
        value[k] = ((Instance *)c)->steps >= NAN_AFTER ? NAN : (double)((Instance *)c)->steps;
    return 0;
}
int fmi2GetBooleanStatus(void *c, int kind, int *value) { *value = 0; return 0; }

#define OK(name) int name() { return 0; }
OK(fmi2SetDebugLogging) OK(fmi2SetupExperiment) OK(fmi2EnterInitializationMode) OK(fmi2ExitInitializationMode)
OK(fmi2Terminate) OK(fmi2Reset) OK(fmi2GetInteger) OK(fmi2GetBoolean) OK(fmi2GetString) OK(fmi2SetReal)
OK(fmi2SetInteger) OK(fmi2SetBoolean) OK(fmi2SetString) OK(fmi2GetFMUstate) OK(fmi2SetFMUstate) OK(fmi2FreeFMUstate)
OK(fmi2SerializedFMUstateSize) OK(fmi2SerializeFMUstate) OK(fmi2DeSerializeFMUstate) OK(fmi2GetDirectionalDerivative)
OK(fmi2SetRealInputDerivatives) OK(fmi2GetRealOutputDerivatives) OK(fmi2CancelStep) OK(fmi2GetStatus)
OK(fmi2GetRealStatus) OK(fmi2GetIntegerStatus) OK(fmi2GetStringStatus)
