/* A third-party-style FMU for the master's connection tests, without our
 * framework. Outputs: count (Integer, vr 1) = steps mod 3, odd (Boolean,
 * vr 2) = steps odd, x (Real [bar], vr 6) = steps. Inputs: k (Integer,
 * vr 3), flag (Boolean, vr 4), p (Real [Pa], vr 7). Outputs echo (Real,
 * vr 5) = k + 10*flag and p_seen (Real [Pa], vr 8) = p, of the inputs as
 * last set. */
#include <stdlib.h>

typedef struct { int steps, k, flag; double p; } Instance;

const char *fmi2GetTypesPlatform(void) { return "default"; }
const char *fmi2GetVersion(void) { return "2.0"; }
void *fmi2Instantiate() { return calloc(1, sizeof(Instance)); }
void fmi2FreeInstance(void *c) { free(c); }
int fmi2DoStep(void *c) { ((Instance *)c)->steps++; return 0; }
int fmi2GetReal(void *c, const unsigned *vr, size_t n, double *value) {
    Instance *i = c;
    for (size_t j = 0; j < n; j++)
        value[j] = vr[j] == 5 ? i->k + 10.0 * i->flag : vr[j] == 6 ? (double)i->steps : vr[j] == 8 ? i->p : 0.0;
    return 0;
}
int fmi2SetReal(void *c, const unsigned *vr, size_t n, const double *value) {
    for (size_t j = 0; j < n; j++)
        if (vr[j] == 7) ((Instance *)c)->p = value[j];
    return 0;
}
int fmi2GetInteger(void *c, const unsigned *vr, size_t n, int *value) {
    for (size_t j = 0; j < n; j++) value[j] = vr[j] == 1 ? ((Instance *)c)->steps % 3 : 0;
    return 0;
}
int fmi2SetInteger(void *c, const unsigned *vr, size_t n, const int *value) {
    for (size_t j = 0; j < n; j++)
        if (vr[j] == 3) ((Instance *)c)->k = value[j];
    return 0;
}
int fmi2GetBoolean(void *c, const unsigned *vr, size_t n, int *value) {
    for (size_t j = 0; j < n; j++) value[j] = vr[j] == 2 ? ((Instance *)c)->steps % 2 : 0;
    return 0;
}
int fmi2SetBoolean(void *c, const unsigned *vr, size_t n, const int *value) {
    for (size_t j = 0; j < n; j++)
        if (vr[j] == 4) ((Instance *)c)->flag = value[j] != 0;
    return 0;
}
int fmi2GetBooleanStatus(void *c, int kind, int *value) { *value = 0; return 0; }

#define OK(name) int name() { return 0; }
OK(fmi2SetDebugLogging) OK(fmi2SetupExperiment) OK(fmi2EnterInitializationMode) OK(fmi2ExitInitializationMode)
OK(fmi2Terminate) OK(fmi2Reset) OK(fmi2GetString) OK(fmi2SetString) OK(fmi2GetFMUstate) OK(fmi2SetFMUstate)
OK(fmi2FreeFMUstate) OK(fmi2SerializedFMUstateSize) OK(fmi2SerializeFMUstate) OK(fmi2DeSerializeFMUstate)
OK(fmi2GetDirectionalDerivative) OK(fmi2SetRealInputDerivatives) OK(fmi2GetRealOutputDerivatives) OK(fmi2CancelStep)
OK(fmi2GetStatus) OK(fmi2GetRealStatus) OK(fmi2GetIntegerStatus) OK(fmi2GetStringStatus)
