/*
 * io_stream.h - where bytes go (sinks) and come from (sources).
 *
 * The encoder writes strictly forward (docs/format.md), so a sink is either a file
 * written as a temporary "PATH.XXXXXXXX.partial" of its own (created exclusively,
 * never through a symbolic link), synced and renamed on commit, or the caller's
 * callback.
 * A source reads at arbitrary offsets from a file or from borrowed memory.
 */
#ifndef STM_IO_STREAM_H
#define STM_IO_STREAM_H

#include "internal.h"

#include <stdio.h>

typedef struct stm__sink {
    stm_write_fn write;     /* callback output, or NULL */
    void *opaque;
    FILE *file;             /* file output, or NULL */
    char *path;             /* final path (file output) */
    char *partial_path;     /* path being written */
    const stm__mem *mem;
    uint64_t written;
    int open;
} stm__sink;

void stm__sink_init(stm__sink *s, const stm__mem *mem);
stm_status stm__sink_open_file(stm__sink *s, const char *path, char *detail);
void stm__sink_open_callback(stm__sink *s, stm_write_fn write, void *opaque);
stm_status stm__sink_write(stm__sink *s, const void *data, size_t size, char *detail);
/* Flush, close and rename the partial file into place. */
stm_status stm__sink_commit(stm__sink *s, char *detail);
/* Close and remove a partial file (no-op for callbacks or when committed). */
void stm__sink_abort(stm__sink *s);

typedef struct stm__source {
    const uint8_t *data;    /* memory source, or NULL */
    FILE *file;             /* file source, or NULL */
    uint64_t size;
} stm__source;

stm_status stm__source_open_file(stm__source *src, const char *path, char *detail);
void stm__source_open_memory(stm__source *src, const void *data, size_t size);
void stm__source_close(stm__source *src);
/* Reads exactly n bytes at offset; STM_ERROR_TRUNCATED if they are not all there. */
stm_status stm__source_read(const stm__source *src, uint64_t offset, void *buf, size_t n,
                            char *detail);

#endif
