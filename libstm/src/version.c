/*
 * version.c - library version, status strings and the parameter table.
 */
#include "params.h"
#include "format/container.h"

#include <math.h>

#define STM__STR2(x) #x
#define STM__STR(x) STM__STR2(x)

unsigned stm_version_number(void)
{
    return STM_VERSION_NUMBER;
}

const char *stm_version_string(void)
{
    return STM__STR(STM_VERSION_MAJOR) "." STM__STR(STM_VERSION_MINOR) "." STM__STR(
        STM_VERSION_PATCH);
}

const char *stm_status_string(stm_status status)
{
    switch (status) {
    case STM_OK: return "success";
    case STM_ERROR_INVALID_ARGUMENT: return "invalid argument";
    case STM_ERROR_OUT_OF_MEMORY: return "out of memory";
    case STM_ERROR_IO: return "input/output error";
    case STM_ERROR_CORRUPT: return "corrupt data";
    case STM_ERROR_TRUNCATED: return "truncated data";
    case STM_ERROR_UNSUPPORTED: return "unsupported format version, codec or parameter";
    case STM_ERROR_BAD_STATE: return "call not allowed in the object's current state";
    case STM_ERROR_NUMERIC: return "numerical failure in LAPACK";
    case STM_WARNING_TARGET_MISSED: return "the file is complete but misses a target";
    }
    return "unknown status";
}

/* Defaults are the paper's where it gives them (Section 4, Table 1: w = 5,
 * gamma_init = 20, gamma_max = 50, N_g = 4, omega = 0.99, rho = 20%, eta = 2).
 * The paper gives no lambda; 0 asks for a data-driven value. */
const stm__param_info stm__param_table[STM__NUM_PARAMS] = {
    {STM_PARAM_MODE, "mode", 0, 2, STM_MODE_LONG, 1, STM__RECORD_ALWAYS, 0},
    {STM_PARAM_BLOCK_FRAMES, "block_frames", 1, 4096, 25, 1, STM__RECORD_ALWAYS, 0},
    {STM_PARAM_W, "w", 1, 1000, 5, 1, STM__RECORD_ALWAYS, 0},
    {STM_PARAM_GAMMA_INIT, "gamma_init", 2, 4096, 20, 1, STM__RECORD_ALWAYS, 0},
    {STM_PARAM_GAMMA_MAX, "gamma_max", 2, 4096, 50, 1, STM__RECORD_ALWAYS, 0},
    {STM_PARAM_GROUPS, "groups", 1, 256, 4, 1, STM__RECORD_ALWAYS, 0},
    {STM_PARAM_OMEGA, "omega", 1e-9, 1, 0.99, 0, STM__RECORD_ALWAYS, 0},
    {STM_PARAM_RHO, "rho", 0, 1, 0.2, 0, STM__RECORD_ALWAYS, 0},
    {STM_PARAM_ETA, "eta", 0, 16, 2, 1, STM__RECORD_ALWAYS, 0},
    {STM_PARAM_LAMBDA, "lambda", 0, 1e300, 0, 0, STM__RECORD_ALWAYS, 0},
    {STM_PARAM_QUANT_BITS, "quant_bits", 0, 24, 0, 1, STM__RECORD_ALWAYS, 0},
    {STM_PARAM_THREADS, "threads", 1, 256, 1, 1, STM__RECORD_NEVER, 0},
    {STM_PARAM_ZLIB_LEVEL, "zlib_level", 1, 9, 6, 1, STM__RECORD_ALWAYS, 0},
    {STM_PARAM_CODEC, "codec", 1, 3, STM_CODEC_TRAJECTORY, 1, STM__RECORD_ALWAYS, 0},
    {STM_PARAM_STEP, "step", 0, 1e29, 0, 0, STM__RECORD_ALWAYS, 0}, /* STM__TRAJ_STEP_MAX */
    {STM_PARAM_TARGET_KG, "target_kg", 0, 100, 0, 0, STM__RECORD_ALWAYS, 0}, /* 0.5 before 0.6.0 */
    {STM_PARAM_TARGET_STED, "target_sted", 0, 10, 0, 0, STM__RECORD_ALWAYS, 0},
    {STM_PARAM_MAX_ERROR, "max_error", 0, 1e30, 0, 0, STM__RECORD_ALWAYS, 0},
    {STM_PARAM_MAX_ERROR_REL, "max_error_rel", 0, 1, 0, 0, STM__RECORD_ALWAYS, 0},
    {STM_PARAM_LONG_BLOCK_FRAMES, "long_block_frames", 2, 65536, 512, 1, STM__RECORD_ALWAYS, 0},
    {STM_PARAM_BUFFER_MB, "buffer_mb", 1, 1048576, 1024, 1, STM__RECORD_ALWAYS, 0},
    {STM_PARAM_REFERENCE_EXTENT, "reference_extent", 0, 1e300, 0, 0, STM__RECORD_IF_SET, 0},
    {STM_PARAM_TARGET_MOTION, "target_motion", 0, 100, 5, 0, STM__RECORD_IF_SET, 0},
    {STM_PARAM_TARGET_NORMAL, "target_normal", 0, 180, 0, 0, STM__RECORD_IF_SET, 0},
    {STM_PARAM_TARGET_NORMAL_P95, "target_normal_p95", 0, 180, 0, 0, STM__RECORD_IF_SET, 0},
    {STM_PARAM_REORDER, "reorder", 0, 2, 0, 1, STM__RECORD_IF_SET, 0},
    /* Experimental (stm.h, STM_EXPERIMENTAL): tuning knobs of the trajectory codec. */
    {STM_PARAM_EXPERIMENTAL_KEEP_FACTOR, "experimental_keep_factor", 0, 1e9, 0, 0,
     STM__RECORD_IF_SET, 1},
    {STM_PARAM_EXPERIMENTAL_MAX_GROUPS, "experimental_max_groups", 1, 16, 16, 1,
     STM__RECORD_IF_SET, 1},
    {STM_PARAM_EXPERIMENTAL_BASIS_STEP_FACTOR, "experimental_basis_step_factor", 0, 64, 0, 0,
     STM__RECORD_IF_SET, 1},
};

int stm__param_index(stm_param id)
{
    int i;
    for (i = 0; i < STM__NUM_PARAMS; i++)
        if (stm__param_table[i].id == id)
            return i;
    return -1;
}

const stm__param_info *stm__param_lookup(stm_param id)
{
    int i = stm__param_index(id);
    return i < 0 ? NULL : &stm__param_table[i];
}

void stm__params_defaults(stm__params *p)
{
    int i;
    for (i = 0; i < STM__NUM_PARAMS; i++)
        p->value[i] = stm__param_table[i].default_value;
}

double stm__param_get(const stm__params *p, stm_param id)
{
    int i = stm__param_index(id);
    return i < 0 ? 0.0 : p->value[i];
}

uint32_t stm__param_u32(const stm__params *p, stm_param id)
{
    return (uint32_t)stm__param_get(p, id);
}

stm_status stm_param_bounds(stm_param param, double *min_value, double *max_value,
                            double *default_value)
{
    const stm__param_info *info = stm__param_lookup(param);
    if (!info)
        return STM_ERROR_INVALID_ARGUMENT;
    if (min_value)
        *min_value = info->min_value;
    if (max_value)
        *max_value = info->max_value;
    if (default_value)
        *default_value = info->default_value;
    return STM_OK;
}

const char *stm_param_name(stm_param param)
{
    const stm__param_info *info = stm__param_lookup(param);
    return info ? info->name : NULL;
}

unsigned stm_param_count(void)
{
    unsigned n = 0;
    int i;
    for (i = 0; i < STM__NUM_PARAMS; i++)
        n += !stm__param_table[i].experimental;
    return n;
}

stm_param stm_param_at(unsigned index)
{
    int i;
    for (i = 0; i < STM__NUM_PARAMS; i++)
        if (!stm__param_table[i].experimental && index-- == 0)
            return stm__param_table[i].id;
    return (stm_param)0;
}

const char *stm_codec_name(stm_codec codec)
{
    switch (codec) {
    case STM_CODEC_PAPER: return "paper";
    case STM_CODEC_QUANTIZED: return "quantized";
    case STM_CODEC_TRAJECTORY: return "trajectory";
    }
    return NULL;
}

const char *stm_mode_name(stm_mode mode)
{
    switch (mode) {
    case STM_MODE_FIXED: return "fixed";
    case STM_MODE_ADAPTIVE: return "adaptive";
    case STM_MODE_LONG: return "long";
    }
    return NULL;
}

stm_status stm_probe(const void *data, size_t size, unsigned *format_version)
{
    const uint8_t *p = (const uint8_t *)data;
    size_t n = size < STM__MAGIC_SIZE ? size : STM__MAGIC_SIZE;
    unsigned major, minor;
    if (!data && size)
        return STM_ERROR_INVALID_ARGUMENT;
    if (n > 0 && memcmp(p, STM__MAGIC, n) != 0)
        return STM_ERROR_CORRUPT;
    if (size < STM_PROBE_BYTES)
        return STM_ERROR_TRUNCATED;
    major = stm__get_u16(p + 8);
    minor = stm__get_u16(p + 10);
    if (format_version)
        *format_version = major * 256u + minor;
    return major == STM_FORMAT_VERSION_MAJOR && minor <= STM_FORMAT_VERSION_MINOR
               ? STM_OK
               : STM_ERROR_UNSUPPORTED;
}
