/*
 * cli_common.c - what the commands of the `stm` tool share: messages, the command-line
 * parser, number parsing, the progress line, inputs (.stm or animation), cells, batch
 * sizes and the JSON writers.
 */
#include "cli_common.h"

#include <ctype.h>
#include <math.h>
#include <pthread.h>
#include <signal.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

/* ---------------------------------------------------------------------------------
 * Messages
 * ------------------------------------------------------------------------------ */

/* Print "stm: error: ..." and return `code`. */
int report(int code, const char *fmt, ...)
{
    va_list ap;
    fflush(stdout);
    fputs("stm: error: ", stderr);
    va_start(ap, fmt);
    vfprintf(stderr, fmt, ap);
    va_end(ap);
    fputc('\n', stderr);
    return code;
}

void warning(const char *fmt, ...)
{
    va_list ap;
    fflush(stdout);
    fputs("stm: warning: ", stderr);
    va_start(ap, fmt);
    vfprintf(stderr, fmt, ap);
    va_end(ap);
    fputc('\n', stderr);
}

/* The library's detail message if it has one, else the status string. */
const char *detail_or_status(const char *detail, stm_status st)
{
    return detail && *detail ? detail : stm_status_string(st);
}

double now_seconds(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

int is_directory(const char *path)
{
    struct stat sb;
    return stat(path, &sb) == 0 && S_ISDIR(sb.st_mode);
}

int same_file(const char *a, const char *b)
{
    struct stat sa, sb;
    return stat(a, &sa) == 0 && stat(b, &sb) == 0 && sa.st_dev == sb.st_dev &&
           sa.st_ino == sb.st_ino;
}

/* Shortest %g form of x that reads back as the same double. */
void format_double(char *buf, size_t size, double x)
{
    int prec;
    if (x == floor(x) && fabs(x) < 1e15) {
        snprintf(buf, size, "%.0f", x);
        return;
    }
    for (prec = 1; prec <= 17; ++prec) {
        snprintf(buf, size, "%.*g", prec, x);
        if (strtod(buf, NULL) == x)
            return;
    }
}

/* ---------------------------------------------------------------------------------
 * Interruption
 * ------------------------------------------------------------------------------ */

static const int interrupt_signals[] = {SIGINT, SIGTERM, SIGHUP};
#define NUM_INTERRUPT_SIGNALS (sizeof interrupt_signals / sizeof interrupt_signals[0])

/* What the handler reads: set by the main thread, with the signals blocked where it
 * matters.  The file name is a copy in a static buffer (never freed); `interrupt_file_set`
 * says whether it holds one. */
static char interrupt_file[8192];
static volatile sig_atomic_t interrupt_file_set;
static const stm_aio_obj_dir_writer *volatile interrupt_dir_writer;
static volatile sig_atomic_t interrupt_newline_first; /* stderr is a terminal */
static sigset_t interrupt_saved_mask;

/* write() all of a NUL-terminated string to stderr; async-signal-safe. */
static void put_stderr(const char *s)
{
    size_t n = 0;
    while (s[n])
        ++n;
    while (n > 0) {
        ssize_t k = write(STDERR_FILENO, s, n);
        if (k <= 0)
            return;
        s += k;
        n -= (size_t)k;
    }
}

static void on_interrupt(int sig)
{
    const char *name = sig == SIGINT ? "SIGINT" : sig == SIGTERM ? "SIGTERM" : "SIGHUP";
    if (interrupt_file_set)
        unlink(interrupt_file);
    if (interrupt_dir_writer)
        stm_aio_obj_dir_writer_remove_temporary(interrupt_dir_writer);
    if (interrupt_newline_first)
        put_stderr("\n"); /* after a progress line or the terminal's ^C */
    put_stderr("stm: error: interrupted by ");
    put_stderr(name);
    put_stderr("\n");
    _exit(128 + sig);
}

void interrupt_install(void)
{
    struct sigaction sa;
    size_t k;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_interrupt;
    sigemptyset(&sa.sa_mask);
    for (k = 0; k < NUM_INTERRUPT_SIGNALS; ++k)
        sigaddset(&sa.sa_mask, interrupt_signals[k]); /* one handler at a time */
    interrupt_newline_first = isatty(STDERR_FILENO);
    for (k = 0; k < NUM_INTERRUPT_SIGNALS; ++k) {
        struct sigaction old;
        /* A signal ignored at start stays ignored: a shell without job control starts
         * background jobs so, and nohup does it for SIGHUP. */
        if (sigaction(interrupt_signals[k], NULL, &old) == 0 && old.sa_handler == SIG_IGN)
            continue;
        sigaction(interrupt_signals[k], &sa, NULL);
    }
}

void interrupt_hold(void)
{
    sigset_t set;
    size_t k;
    sigemptyset(&set);
    for (k = 0; k < NUM_INTERRUPT_SIGNALS; ++k)
        sigaddset(&set, interrupt_signals[k]);
    /* The calling thread's mask (the encoder may run worker threads): a signal is then
     * handled by a thread that does not block it, or by this one at release. */
    pthread_sigmask(SIG_BLOCK, &set, &interrupt_saved_mask);
}

void interrupt_release(void)
{
    pthread_sigmask(SIG_SETMASK, &interrupt_saved_mask, NULL);
}

void interrupt_set_file(const char *path)
{
    interrupt_file_set = 0;
    if (path && strlen(path) < sizeof interrupt_file) {
        memcpy(interrupt_file, path, strlen(path) + 1);
        interrupt_file_set = 1;
    }
}

void interrupt_set_dir_writer(const stm_aio_obj_dir_writer *writer)
{
    interrupt_dir_writer = writer;
}

/* ---------------------------------------------------------------------------------
 * Command-line parsing: options anywhere, "--name value" or "--name=value",
 * "-o value", and "--" ending the options.
 * ------------------------------------------------------------------------------ */

void args_init(args *a, const char *command, int argc, char **argv)
{
    memset(a, 0, sizeof *a);
    a->argc = argc;
    a->argv = argv;
    a->command = command;
}

/* Advance; returns 0 at the end. */
int args_next(args *a)
{
    const char *s;
    a->name = a->inline_value = a->positional = NULL;
    if (a->i >= a->argc)
        return 0;
    s = a->argv[a->i++];
    if (!a->options_done && strcmp(s, "--") == 0) {
        a->options_done = 1;
        return args_next(a);
    }
    if (!a->options_done && s[0] == '-' && s[1] != '\0') {
        static char namebuf[64];
        const char *eq = strchr(s, '=');
        if (s[1] == '-' && eq && (size_t)(eq - s) < sizeof namebuf) {
            memcpy(namebuf, s, (size_t)(eq - s));
            namebuf[eq - s] = '\0';
            a->name = namebuf;
            a->inline_value = eq + 1;
        } else {
            a->name = s;
        }
        return 1;
    }
    a->positional = s;
    return 1;
}

/* Value of the current option: inline or the next argument.  NULL (after printing a
 * usage error) if missing. */
const char *args_value(args *a)
{
    if (a->inline_value)
        return a->inline_value;
    if (a->i < a->argc)
        return a->argv[a->i++];
    report(EXIT_USAGE, "%s: option %s needs a value (see 'stm %s --help')", a->command,
           a->name, a->command);
    return NULL;
}

int args_is(const args *a, const char *long_name, const char *short_name)
{
    if (!a->name)
        return 0;
    return strcmp(a->name, long_name) == 0 ||
           (short_name && strcmp(a->name, short_name) == 0);
}

int unknown_option(const args *a)
{
    return report(EXIT_USAGE, "%s: unknown option %s (see 'stm %s --help')", a->command,
                  a->name, a->command);
}

int reject_inline_value(const args *a)
{
    if (a->inline_value)
        return report(EXIT_USAGE, "%s: option %s takes no value", a->command, a->name);
    return 0;
}

int parse_number(const char *s, double *out)
{
    char *end;
    double d;
    if (!s || !*s || isspace((unsigned char)*s))
        return 0;
    d = strtod(s, &end);
    if (end == s || *end != '\0' || !isfinite(d))
        return 0;
    *out = d;
    return 1;
}

int parse_u64(const char *s, uint64_t *out)
{
    uint64_t v = 0;
    if (!s || !*s)
        return 0;
    for (; *s; ++s) {
        if (!isdigit((unsigned char)*s))
            return 0;
        if (v > (UINT64_MAX - 9) / 10)
            return 0;
        v = v * 10 + (uint64_t)(*s - '0');
    }
    *out = v;
    return 1;
}

/* ---------------------------------------------------------------------------------
 * Progress line
 * ------------------------------------------------------------------------------ */

void progress_init(progress *p, const char *verb, uint64_t total, int quiet)
{
    p->verb = verb;
    p->total = total;
    p->last_time = 0;
    p->last_decile = 0;
    if (quiet || total == 0)
        p->mode = 0;
    else if (isatty(STDERR_FILENO))
        p->mode = 1;
    else
        p->mode = total > 1000 ? 2 : 0;
}

void progress_update(progress *p, uint64_t done)
{
    double t;
    int pct = (int)(100.0 * (double)done / (double)p->total);
    if (p->mode == 1) {
        t = now_seconds();
        if (done < p->total && t - p->last_time < 0.1)
            return;
        p->last_time = t;
        fprintf(stderr, "\r%s: frame %llu/%llu (%d%%)", p->verb, (unsigned long long)done,
                (unsigned long long)p->total, pct);
        fflush(stderr);
    } else if (p->mode == 2) {
        int decile = pct / 10;
        if (decile > p->last_decile) {
            p->last_decile = decile;
            fprintf(stderr, "%s: frame %llu/%llu (%d%%)\n", p->verb,
                    (unsigned long long)done, (unsigned long long)p->total, pct);
        }
    }
}

/* End the carriage-return line (also before an error message). */
void progress_end(progress *p)
{
    if (p->mode == 1 && p->last_time > 0)
        fputc('\n', stderr);
    p->mode = 0;
}

/* ---------------------------------------------------------------------------------
 * Inputs
 * ------------------------------------------------------------------------------ */

/* A .stm stream by its first bytes (stm_probe; one of a newer version too, so that
 * opening it says why it cannot be read). */
static int file_has_stm_magic(const char *path)
{
    unsigned char head[STM_PROBE_BYTES];
    stm_status st = STM_ERROR_CORRUPT;
    FILE *fp;
    if (is_directory(path))
        return 0;
    fp = fopen(path, "rb");
    if (fp) {
        st = stm_probe(head, fread(head, 1, sizeof head, fp), NULL);
        fclose(fp);
    }
    return st == STM_OK || st == STM_ERROR_UNSUPPORTED;
}

int is_stm_path(const char *path)
{
    return stm_aio_ends_with_ci(path, ".stm") || file_has_stm_magic(path);
}

/* Open an animation (not .stm) for streaming; prints the error and returns the exit
 * code on failure. */
int open_animation(const char *path, stm_aio_reader **reader)
{
    char err[1024];
    stm_aio_status st = stm_aio_reader_open(reader, path, STM_AIO_FORMAT_AUTO, err,
                                            sizeof err);
    if (st != STM_AIO_OK)
        return report(EXIT_DATA, "%s", err);
    return 0;
}

void cells_free(cells *c)
{
    free(c->types);
    free(c->offsets);
    free(c->conn);
    memset(c, 0, sizeof *c);
}

int cells_from_mesh(cells *c, const stm_aio_mesh *m)
{
    size_t nconn = m->cell_offsets[m->num_cells];
    memset(c, 0, sizeof *c);
    c->types = (uint8_t *)malloc(m->num_cells ? m->num_cells : 1);
    c->offsets = (uint32_t *)malloc((m->num_cells + 1) * sizeof(uint32_t));
    c->conn = (uint32_t *)malloc((nconn ? nconn : 1) * sizeof(uint32_t));
    if (!c->types || !c->offsets || !c->conn) {
        cells_free(c);
        return 0;
    }
    memcpy(c->types, m->cell_types, m->num_cells);
    memcpy(c->offsets, m->cell_offsets, (m->num_cells + 1) * sizeof(uint32_t));
    memcpy(c->conn, m->connectivity, nconn * sizeof(uint32_t));
    c->num_cells = m->num_cells;
    c->present = 1;
    return 1;
}

int cells_from_decoder(cells *c, const stm_decoder *dec)
{
    size_t n = stm_decoder_num_cells(dec), k = stm_decoder_connectivity_size(dec);
    memset(c, 0, sizeof *c);
    c->types = (uint8_t *)malloc(n ? n : 1);
    c->offsets = (uint32_t *)malloc((n + 1) * sizeof(uint32_t));
    c->conn = (uint32_t *)malloc((k ? k : 1) * sizeof(uint32_t));
    if (!c->types || !c->offsets || !c->conn ||
        stm_decoder_get_cells(dec, c->types, c->offsets, c->conn) != STM_OK) {
        cells_free(c);
        return 0;
    }
    c->num_cells = n;
    c->present = 1;
    return 1;
}

/* Frames per batch for frames of V vertices. */
size_t batch_frames(uint32_t num_vertices)
{
    size_t per = (size_t)num_vertices * 3 * sizeof(float);
    size_t n = BATCH_FRAMES;
    while (n > 1 && per * n > BATCH_BYTES)
        n /= 2;
    return n;
}

int check_segments(stm_decoder *dec, const char *path, uint64_t first, uint64_t count)
{
    uint32_t s0, s1, s;
    stm_status st;
    if (count == 0)
        return 0;
    st = stm_decoder_segment_of_frame(dec, first, &s0, NULL, NULL);
    if (st == STM_OK)
        st = stm_decoder_segment_of_frame(dec, first + count - 1, &s1, NULL, NULL);
    if (st != STM_OK)
        return report(EXIT_DATA, "%s: %s", path,
                      detail_or_status(stm_decoder_error_detail(dec), st));
    for (s = s0; s <= s1; ++s) {
        st = stm_decoder_segment_info(dec, s, NULL, NULL, NULL, NULL, NULL, NULL);
        if (st != STM_OK)
            return report(EXIT_DATA, "%s: segment %lu: %s", path, (unsigned long)s,
                          detail_or_status(stm_decoder_error_detail(dec), st));
    }
    return 0;
}

void format_size(char *buf, size_t size, double bytes)
{
    if (bytes >= 1e9)
        snprintf(buf, size, "%.1f GB", bytes / 1e9);
    else if (bytes >= 1e6)
        snprintf(buf, size, "%.1f MB", bytes / 1e6);
    else
        snprintf(buf, size, "%.0f bytes", bytes);
}

float *alloc_frames_or_report(uint64_t frames, uint32_t num_vertices, const char *prefix)
{
    double bytes = (double)frames * (double)num_vertices * 3.0 * (double)sizeof(float);
    uint64_t n = (uint64_t)num_vertices * 3u;
    float *p = NULL;
    char size[32];
    if (frames == 0 || n <= (uint64_t)((size_t)-1) / sizeof(float) / frames)
        p = (float *)malloc(frames ? (size_t)(n * frames) * sizeof(float) : 1);
    if (p)
        return p;
    format_size(size, sizeof size, bytes);
    if (frames == 1)
        report(EXIT_DATA, "%s%sout of memory: a frame of %lu vertices needs %s",
               prefix ? prefix : "", prefix ? ": " : "", (unsigned long)num_vertices, size);
    else
        report(EXIT_DATA, "%s%sout of memory: %llu frames of %lu vertices need %s",
               prefix ? prefix : "", prefix ? ": " : "", (unsigned long long)frames,
               (unsigned long)num_vertices, size);
    return NULL;
}

int open_decoder(const char *path, stm_decoder **dec)
{
    stm_status st;
    if (stm_decoder_create(dec, NULL) != STM_OK)
        return report(EXIT_DATA, "out of memory");
    st = stm_decoder_open_file(*dec, path);
    if (st != STM_OK) {
        int rc = report(EXIT_DATA, "%s: %s", path,
                        detail_or_status(stm_decoder_error_detail(*dec), st));
        stm_decoder_free(*dec);
        *dec = NULL;
        return rc;
    }
    return 0;
}

/* ---------------------------------------------------------------------------------
 * JSON output (hand-written)
 * ------------------------------------------------------------------------------ */

void json_string(FILE *out, const char *s)
{
    const unsigned char *p = (const unsigned char *)s;
    fputc('"', out);
    while (*p) {
        unsigned char ch = *p;
        if (ch == '"' || ch == '\\') {
            fputc('\\', out);
            fputc(ch, out);
            ++p;
        } else if (ch < 0x20) {
            fprintf(out, "\\u%04x", ch);
            ++p;
        } else if (ch < 0x80) {
            fputc(ch, out);
            ++p;
        } else {
            /* Pass valid UTF-8 through; replace invalid bytes by U+FFFD. */
            int len = ch >= 0xf0 && ch <= 0xf4 ? 4 : ch >= 0xe0 ? 3 : ch >= 0xc2 ? 2 : 0;
            int k, ok = len > 0 && ch < 0xf5;
            for (k = 1; ok && k < len; ++k)
                ok = (p[k] & 0xc0) == 0x80;
            if (ok) {
                fwrite(p, 1, (size_t)len, out);
                p += len;
            } else {
                fputs("\\ufffd", out);
                ++p;
            }
        }
    }
    fputc('"', out);
}

void json_number(FILE *out, double x)
{
    char buf[40];
    if (!isfinite(x)) {
        fputs("null", out);
        return;
    }
    if (x == floor(x) && fabs(x) < 9007199254740992.0) {
        fprintf(out, "%.0f", x);
        return;
    }
    format_double(buf, sizeof buf, x);
    fputs(buf, out);
}
