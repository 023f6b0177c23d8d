/* Temporary: the array API of stm.h before its implementation lands (issue 15). */
#include "internal.h"

size_t stm_dtype_size(stm_dtype dtype)
{
    switch (dtype) {
    case STM_DTYPE_INT8: case STM_DTYPE_UINT8: return 1;
    case STM_DTYPE_INT16: case STM_DTYPE_UINT16: return 2;
    case STM_DTYPE_INT32: case STM_DTYPE_UINT32: case STM_DTYPE_FLOAT32: return 4;
    case STM_DTYPE_INT64: case STM_DTYPE_UINT64: case STM_DTYPE_FLOAT64: return 8;
    }
    return 0;
}
const char *stm_dtype_name(stm_dtype dtype) { (void)dtype; return NULL; }
stm_status stm_encoder_add_array(stm_encoder *enc, const char *name, stm_association a,
                                 stm_dtype d, uint32_t c, uint32_t f, uint32_t *i)
{ (void)enc; (void)name; (void)a; (void)d; (void)c; (void)f; (void)i; return STM_ERROR_UNSUPPORTED; }
stm_status stm_encoder_set_array_bound(stm_encoder *enc, uint32_t i, double a, double b, double c)
{ (void)enc; (void)i; (void)a; (void)b; (void)c; return STM_ERROR_UNSUPPORTED; }
stm_status stm_encoder_push_array(stm_encoder *enc, uint32_t i, const void *v, size_t n)
{ (void)enc; (void)i; (void)v; (void)n; return STM_ERROR_UNSUPPORTED; }
stm_status stm_encoder_array_stats(const stm_encoder *enc, uint32_t i, stm_array_stats *s)
{ (void)enc; (void)i; (void)s; return STM_ERROR_UNSUPPORTED; }
uint32_t stm_decoder_num_arrays(const stm_decoder *dec) { (void)dec; return 0; }
stm_status stm_decoder_array_info(const stm_decoder *dec, uint32_t i, stm_array_info *info)
{ (void)dec; (void)i; (void)info; return STM_ERROR_UNSUPPORTED; }
stm_status stm_decoder_find_array(const stm_decoder *dec, const char *n, stm_association a, uint32_t *i)
{ (void)dec; (void)n; (void)a; (void)i; return STM_ERROR_UNSUPPORTED; }
stm_status stm_decoder_read_array(stm_decoder *dec, uint32_t i, uint64_t f, uint64_t c, void *v)
{ (void)dec; (void)i; (void)f; (void)c; (void)v; return STM_ERROR_UNSUPPORTED; }
stm_status stm_decoder_array_stats(stm_decoder *dec, uint32_t i, stm_array_stats *s)
{ (void)dec; (void)i; (void)s; return STM_ERROR_UNSUPPORTED; }
