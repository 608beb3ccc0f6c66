/* FMI 1.0's types and calling conventions for the hand-written test FMUs, written out here
 * (no header needed). Define FMI1_ID (the model identifier) first: FN(fmiDoStep) is then
 * <modelIdentifier>_fmiDoStep, as FMI 1.0 names every function. */
#ifndef FMI1_TYPES_H
#define FMI1_TYPES_H
#include <stddef.h>

typedef void *fmiComponent;
typedef unsigned int fmiValueReference;
typedef double fmiReal;
typedef int fmiInteger;
typedef char fmiBoolean;
typedef const char *fmiString;
typedef enum { fmiOK, fmiWarning, fmiDiscard, fmiError, fmiFatal } fmiStatus;
typedef struct {
    void (*logger)(fmiComponent, fmiString, fmiStatus, fmiString, fmiString, ...);
    void *(*allocateMemory)(size_t, size_t);
    void (*freeMemory)(void *);
    void (*stepFinished)(fmiComponent, fmiStatus);
} fmiCallbackFunctions;

#define CAT2(a, b) a##b
#define CAT(a, b) CAT2(a, b)
#define FN(name) CAT(FMI1_ID, CAT(_, name))
#define EXPORT __attribute__((visibility("default")))

#endif
