/*
 * payload_pca.h - payload codecs 1 (float32, the paper's storage) and 2 (uniform
 * quantization) of docs/format.md: serialisation of the PCA groups of one segment
 * followed by zlib (Section 4.4, Eq. 6-7).
 */
#ifndef STM_PAYLOAD_PCA_H
#define STM_PAYLOAD_PCA_H

#include "format/container.h"
#include "paper/pca.h"

/* Quantized form of a group for codec 2: integer codes and (min, step) per run, in
 * the run order of docs/format.md (3 centre axes, k score columns, k coefficient
 * components). */
typedef struct stm__quant_group {
    uint32_t *codes;      /* 3 tau + k n + k tau codes */
    float *min_step;      /* 2 (3 + 2k) floats */
} stm__quant_group;

/* Quantizes the centre and the score matrix of `g` with `bits` bits, storing codes
 * in `q` and replacing the values in `g` by their decoded values (so the encoder can
 * fit the coefficients to what the decoder will see). */
stm_status stm__quantize_basis(const stm__mem *mem, stm__pca_group *g, uint32_t bits,
                               stm__quant_group *q);
/* Quantizes the coefficients (after the refit), likewise. */
void stm__quantize_coeff(stm__pca_group *g, uint32_t bits, stm__quant_group *q);
void stm__quant_group_free(const stm__mem *mem, stm__quant_group *q);

/* Raw payload bytes of one group. */
uint64_t stm__payload_group_size(uint32_t codec, uint32_t bits, uint32_t n, uint32_t tau,
                                 uint32_t k);

/* Appends the zlib payload of the groups to `out`; *raw_size receives its inflated
 * size.  For codec 2, `quant` holds the codes of each group. */
stm_status stm__payload_encode(const stm__mem *mem, uint32_t codec, uint32_t bits,
                               const stm__pca_group *groups, const stm__quant_group *quant,
                               uint32_t num_groups, int level, stm__buf *out,
                               uint64_t *raw_size, char *detail);

/* Inflates and parses the payload of a parsed segment into `groups` (num_groups
 * entries, allocated here; free each with stm__pca_group_free).  `scratch` is reused
 * between calls for the inflated bytes. */
stm_status stm__payload_decode(const stm__mem *mem, const stm__segment *seg,
                               stm__pca_group *groups, stm__buf *scratch, char *detail);

#endif
