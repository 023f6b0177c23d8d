/*
 * stm_cli.c - the `stm` command-line tool: encode, decode, info, compare.
 *
 * Here: main(), the command dispatch and the main help.  Each command lives in its own
 * file (cmd_encode.c, cmd_decode.c, cmd_info.c, cmd_compare.c) with its help text;
 * what they share is in cli_common.c.
 *
 * Exit status: 0 success, 1 usage error (bad command line, parameter out of range),
 * 2 data or I/O error (missing or malformed input, corrupt .stm, write failure).
 * Errors are one line on stderr starting with "stm: error: ".  Outputs are never left
 * half-written: the encoder writes a temporary OUT.stm.XXXXXXXX.partial of its own and
 * renames it on success (and removes it when freed unfinished); the writers of anim_io
 * do the same.
 */
#include "cli_common.h"
#include "cli_blas.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static void print_main_help(FILE *out)
{
    fprintf(out,
            "usage: stm COMMAND [ARGS]\n"
            "\n"
            "Compress deforming mesh animations into .stm files (libstm %s).\n"
            "\n"
            "commands:\n"
            "  encode   compress a PC2/MDD point cache or a sequence of OBJ frames\n"
            "  decode   decompress a .stm file to PC2 or OBJ frames\n"
            "  info     describe a .stm file (header, segments, sizes)\n"
            "  compare  measure the error between two animations (KG, STED, normals, max error)\n"
            "  help     show this help, or 'stm help COMMAND'\n"
            "\n"
            "options: --version, --help\n"
            "Exit status: 0 success, 1 usage error, 2 data or I/O error.\n",
            stm_version_string());
}

/* ---------------------------------------------------------------------------------
 * main
 * ------------------------------------------------------------------------------ */

static int show_help_for(const char *command)
{
    if (strcmp(command, "encode") == 0)
        print_encode_help(stdout);
    else if (strcmp(command, "decode") == 0)
        print_decode_help(stdout);
    else if (strcmp(command, "info") == 0)
        print_info_help(stdout);
    else if (strcmp(command, "compare") == 0)
        print_compare_help(stdout);
    else if (strcmp(command, "help") == 0 || strcmp(command, "--help") == 0 ||
             strcmp(command, "-h") == 0)
        print_main_help(stdout);
    else
        return report(EXIT_USAGE, "unknown command '%s' (see 'stm help')", command);
    return 0;
}

int main(int argc, char **argv)
{
    const char *cmd;
    choose_blas_threads(); /* cli_blas.c: and under a memory limit, before main */
    if (argc < 2)
        return report(EXIT_USAGE, "no command given (see 'stm help')");
    cmd = argv[1];
    if (strcmp(cmd, "--version") == 0 || strcmp(cmd, "-V") == 0 ||
        strcmp(cmd, "version") == 0) {
        printf("stm %d.%d.%d (libstm %s, .stm format %d.%d)\n", STM_VERSION_MAJOR,
               STM_VERSION_MINOR, STM_VERSION_PATCH, stm_version_string(),
               STM_FORMAT_VERSION_MAJOR, STM_FORMAT_VERSION_MINOR);
        if (stm_version_number() != STM_VERSION_NUMBER)
            warning("built against libstm %d.%d.%d but running with %s", STM_VERSION_MAJOR,
                    STM_VERSION_MINOR, STM_VERSION_PATCH, stm_version_string());
        return 0;
    }
    if (strcmp(cmd, "--help") == 0 || strcmp(cmd, "-h") == 0) {
        print_main_help(stdout);
        return 0;
    }
    if (strcmp(cmd, "help") == 0) {
        if (argc > 2)
            return show_help_for(argv[2]);
        print_main_help(stdout);
        return 0;
    }
    if (strcmp(cmd, "encode") == 0)
        return cmd_encode(argc - 2, argv + 2);
    if (strcmp(cmd, "decode") == 0)
        return cmd_decode(argc - 2, argv + 2);
    if (strcmp(cmd, "info") == 0)
        return cmd_info(argc - 2, argv + 2);
    if (strcmp(cmd, "compare") == 0)
        return cmd_compare(argc - 2, argv + 2);
    if (cmd[0] == '-')
        return report(EXIT_USAGE, "unknown option %s (see 'stm help')", cmd);
    return report(EXIT_USAGE, "unknown command '%s' (see 'stm help')", cmd);
}
