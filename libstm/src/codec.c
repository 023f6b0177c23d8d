/*
 * codec.c - the table of payload codecs (codec.h), indexed by SEGM codec id.
 */
#include "codec.h"

static const stm__codec_ops *const codecs[] = {
    NULL,                   /* 0: never a codec id */
    &stm__codec_paper,      /* 1 */
    &stm__codec_quantized,  /* 2 */
    &stm__codec_trajectory, /* 3 */
};

const stm__codec_ops *stm__codec_find(uint32_t id)
{
    return id < sizeof(codecs) / sizeof(codecs[0]) ? codecs[id] : NULL;
}

const stm__codec_ops *stm__codec_for_params(const stm__params *params)
{
    uint32_t id = stm__param_u32(params, STM_PARAM_CODEC);
    if (id == STM_CODEC_PAPER && stm__param_u32(params, STM_PARAM_QUANT_BITS) > 0)
        id = STM_CODEC_QUANTIZED;
    return stm__codec_find(id);
}

int stm__codec_group_fits(uint32_t codec, uint32_t nv, uint32_t tau, uint32_t k)
{
    const stm__codec_ops *ops = stm__codec_find(codec);
    return ops ? ops->group_fits(nv, tau, k) : 1;
}
