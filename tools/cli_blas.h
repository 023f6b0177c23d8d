/*
 * cli_blas.h - how the tool runs OpenBLAS under a memory limit (cli_blas.c).
 */
#ifndef STM_CLI_BLAS_H
#define STM_CLI_BLAS_H

#include "cli_common.h"

/* Ask OpenBLAS, when it is the BLAS in use, for one thread unless the user chose a
 * count (OPENBLAS_NUM_THREADS, GOTO_NUM_THREADS, OMP_NUM_THREADS).  Called first by
 * main(); under a memory limit the tool already started single-threaded. */
void choose_blas_threads(void);

/* Under a memory limit, map OpenBLAS's work buffer of each of the encoder's threads
 * before the encode, fewer threads when fewer fit.  Returns 0, or EXIT_DATA after an
 * "out of memory" message when not one fits.  Call before the output is opened. */
int prepare_blas_for_encoder(stm_encoder *enc);

#endif /* STM_CLI_BLAS_H */
