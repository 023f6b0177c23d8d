/*
 * params.h - the table of encoder parameters (ids in stm.h), shared by the encoder,
 * the container writer (which records them in the header) and the decoder.
 */
#ifndef STM_PARAMS_H
#define STM_PARAMS_H

#include "internal.h"

/* How a parameter is recorded in a file's header (docs/format.md). */
#define STM__RECORD_ALWAYS 0   /* ids 1-21 (format 1.0 and 1.1), thread count aside */
#define STM__RECORD_NEVER 1    /* the thread count: it does not change the output */
#define STM__RECORD_IF_SET 2   /* later ids: only when not at the default, so that files
                                * that do not use them keep their bytes */

typedef struct stm__param_info {
    stm_param id;
    const char *name;
    double min_value, max_value, default_value;
    int integral;        /* 1: the value must be an integer */
    int record;          /* STM__RECORD_* */
    int experimental;    /* 1: behind STM_EXPERIMENTAL, not enumerated by stm_param_at */
} stm__param_info;

/* Number of entries in the table, and the entries in id order. */
#define STM__NUM_PARAMS 29
extern const stm__param_info stm__param_table[STM__NUM_PARAMS];

/* The table entry of `id`, or NULL if unknown. */
const stm__param_info *stm__param_lookup(stm_param id);

/* Current values of every parameter, indexed by table position. */
typedef struct stm__params {
    double value[STM__NUM_PARAMS];
} stm__params;

void stm__params_defaults(stm__params *p);
/* Index of `id` in the table, or -1. */
int stm__param_index(stm_param id);
/* Integer value of a parameter known to be integral. */
uint32_t stm__param_u32(const stm__params *p, stm_param id);
double stm__param_get(const stm__params *p, stm_param id);

#endif
