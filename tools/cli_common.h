/*
 * cli_common.h - what the files of the `stm` tool share: stm_cli.c (main, the command
 * dispatch, the main help), one cmd_*.c file per command, and cli_common.c (messages,
 * argument parsing, the progress line, inputs, cells, JSON).
 *
 * Exit status: 0 success, 1 usage error (bad command line, parameter out of range),
 * 2 data or I/O error (missing or malformed input, corrupt .stm, write failure), 3 a
 * complete output that misses its target (encode without --accept-miss).
 * Errors are one line on stderr starting with "stm: error: ", printed by report().
 *
 * Include this header first: it sets the POSIX feature macros that the system
 * headers must see.
 */
#ifndef STM_CLI_COMMON_H
#define STM_CLI_COMMON_H

#ifndef _POSIX_C_SOURCE
#define _POSIX_C_SOURCE 200809L
#endif
#ifndef _FILE_OFFSET_BITS
#define _FILE_OFFSET_BITS 64
#endif

#include "anim_io.h"
#include "stm.h"

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

enum { EXIT_USAGE = 1, EXIT_DATA = 2, EXIT_MISSED = 3 };

/* Frames handed to the encoder (and decoded) per batch, and the memory cap of a batch. */
#define BATCH_FRAMES 16
#define BATCH_BYTES ((size_t)64 << 20)

#if defined(__GNUC__)
#define CLI_PRINTF(a, b) __attribute__((format(printf, a, b)))
#else
#define CLI_PRINTF(a, b)
#endif

/* ---------------------------------------------------------------------------------
 * Messages and small helpers
 * ------------------------------------------------------------------------------ */

/* Print "stm: error: ..." and return `code`. */
int report(int code, const char *fmt, ...) CLI_PRINTF(2, 3);

/* Print "stm: warning: ...".  (Not warn(): the C library has one.) */
void warning(const char *fmt, ...) CLI_PRINTF(1, 2);

/* The library's detail message if it has one, else the status string. */
const char *detail_or_status(const char *detail, stm_status st);

double now_seconds(void);
int is_directory(const char *path);

/* 1 if both paths name one existing file (the same device and inode: any spelling of
 * the path, a hard link, a symbolic link to it). */
int same_file(const char *a, const char *b);

/* Shortest %g form of x that reads back as the same double. */
void format_double(char *buf, size_t size, double x);

/* ---------------------------------------------------------------------------------
 * Interruption.  During encode and decode, SIGINT, SIGTERM and SIGHUP (each unless it
 * was ignored when the tool started, as in a background job of a shell without job
 * control) remove the temporary output and exit with 128 + the signal number (130,
 * 143, 129), printing "stm: error: interrupted by SIGINT".  The handler calls only
 * unlink(), rmdir(), write() and _exit().
 * ------------------------------------------------------------------------------ */

/* Install the handlers (once, before any output is created). */
void interrupt_install(void);

/* Block the three signals, and unblock them (a signal that came meanwhile is handled
 * at release): around creating, finishing or abandoning an output, so that the
 * handler never sees a temporary output half made or a writer half freed. */
void interrupt_hold(void);
void interrupt_release(void);

/* The temporary file the handler removes (copied into a static buffer; NULL: none),
 * and the OBJ directory writer whose temporary directory it removes (NULL: none; set
 * and clear it while holding, and clear it before the writer is closed or aborted). */
void interrupt_set_file(const char *path);
void interrupt_set_dir_writer(const stm_aio_obj_dir_writer *writer);

/* ---------------------------------------------------------------------------------
 * Command-line parsing: options anywhere, "--name value" or "--name=value",
 * "-o value", and "--" ending the options.
 * ------------------------------------------------------------------------------ */

typedef struct args {
    int argc;
    char **argv;
    int i;
    int options_done;
    const char *command;
    /* current item */
    const char *name;   /* option name ("--omega", "-o") or NULL for a positional */
    const char *inline_value;
    const char *positional;
} args;

/* Start parsing argv (the arguments after the command name) of `command`, which
 * messages name. */
void args_init(args *a, const char *command, int argc, char **argv);

/* Advance; returns 0 at the end. */
int args_next(args *a);

/* Value of the current option: inline or the next argument.  NULL (after printing a
 * usage error) if missing. */
const char *args_value(args *a);

int args_is(const args *a, const char *long_name, const char *short_name);

/* Usage errors about the current option; they return EXIT_USAGE (reject_inline_value
 * 0 when the option has no inline value). */
int unknown_option(const args *a);
int reject_inline_value(const args *a);

/* A whole finite number, or a whole unsigned decimal integer; 1 on success. */
int parse_number(const char *s, double *out);
int parse_u64(const char *s, uint64_t *out);

/* ---------------------------------------------------------------------------------
 * Progress line (stderr)
 * ------------------------------------------------------------------------------ */

typedef struct progress {
    int mode; /* 0 off, 1 carriage-return updates (TTY), 2 a line per 10% (logs) */
    const char *verb;
    uint64_t total;
    double last_time;
    int last_decile;
} progress;

void progress_init(progress *p, const char *verb, uint64_t total, int quiet);
void progress_update(progress *p, uint64_t done);

/* End the carriage-return line (also before an error message). */
void progress_end(progress *p);

/* ---------------------------------------------------------------------------------
 * Inputs
 * ------------------------------------------------------------------------------ */

/* A .stm file: by its extension, or by its magic bytes. */
int is_stm_path(const char *path);

/* Open an animation (not .stm) for streaming; prints the error and returns the exit
 * code on failure. */
int open_animation(const char *path, stm_aio_reader **reader);

/* Open a .stm file; prints the error and returns the exit code on failure. */
int open_decoder(const char *path, stm_decoder **dec);

/* Cells owned by the CLI (copies). */
typedef struct cells {
    int present;
    size_t num_cells;
    uint8_t *types;
    uint32_t *offsets;
    uint32_t *conn;
} cells;

void cells_free(cells *c);

/* Copy the cells of a mesh or of a decoder's file; 0 when out of memory (or the
 * decoder fails). */
int cells_from_mesh(cells *c, const stm_aio_mesh *m);
int cells_from_decoder(cells *c, const stm_decoder *dec);

/* Frames per batch for frames of V vertices. */
size_t batch_frames(uint32_t num_vertices);

/* Check the segments of an open .stm that hold frames [first, first + count) with
 * stm_decoder_segment_info (each chunk read and checked against its CRC, the index and
 * the header; no payload decoded), before any buffer is sized from the header's vertex
 * count: a header whose counts do not match its segments is then reported as the
 * corrupt file it is, before gigabytes are asked for.  Prints the error ("PATH:
 * segment S: ...") and returns the exit code on failure. */
int check_segments(stm_decoder *dec, const char *path, uint64_t first, uint64_t count);

/* "12.9 GB", "65.1 MB" or "900 bytes". */
void format_size(char *buf, size_t size, double bytes);

/* malloc() of the float frames of `frames` frames of V vertices; on failure prints
 * "PREFIX: out of memory: a frame of V vertices needs X GB" (or "N frames of V
 * vertices need X GB") and returns NULL.  `prefix` may be NULL. */
float *alloc_frames_or_report(uint64_t frames, uint32_t num_vertices, const char *prefix);

/* ---------------------------------------------------------------------------------
 * JSON output (hand-written)
 * ------------------------------------------------------------------------------ */

/* A JSON string: escapes, valid UTF-8 passed through, invalid bytes as U+FFFD. */
void json_string(FILE *out, const char *s);

/* A JSON number: integers without a fraction, NaN and Inf as null. */
void json_number(FILE *out, double x);

/* ---------------------------------------------------------------------------------
 * The commands (cmd_*.c): each parses its own arguments (argv after the command
 * name) and returns the exit status; each help goes to `out`.
 * ------------------------------------------------------------------------------ */

int cmd_encode(int argc, char **argv);
int cmd_decode(int argc, char **argv);
int cmd_info(int argc, char **argv);
int cmd_compare(int argc, char **argv);

void print_encode_help(FILE *out);
void print_decode_help(FILE *out);
void print_info_help(FILE *out);
void print_compare_help(FILE *out);

#endif /* STM_CLI_COMMON_H */
