/*
 * regression_driver.c - replays files through a fuzz target's LLVMFuzzerTestOneInput
 * without libFuzzer, so that the checked-in corpus (fuzz/corpus/<target>/: seeds and
 * every crasher ever found) runs inside the ordinary ctest suite with any compiler.
 *
 * Usage: fuzz_<target>_regression FILE_OR_DIR...  (directories are read one level
 * deep, in name order).  Exits non-zero if an argument cannot be read or no input was
 * found; a failing input aborts inside the target.
 */
#define _POSIX_C_SOURCE 200809L
#include <dirent.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static int run_file(const char *path)
{
    FILE *f = fopen(path, "rb");
    uint8_t *data = NULL;
    size_t size = 0, cap = 0, got;
    if (!f) {
        fprintf(stderr, "cannot open %s\n", path);
        return 0;
    }
    do {
        if (size == cap) {
            uint8_t *grown;
            cap = cap ? 2 * cap : 65536;
            grown = (uint8_t *)realloc(data, cap);
            if (!grown) {
                fclose(f);
                free(data);
                fprintf(stderr, "out of memory reading %s\n", path);
                return 0;
            }
            data = grown;
        }
        got = fread(data + size, 1, cap - size, f);
        size += got;
    } while (got > 0);
    fclose(f);
    fprintf(stderr, "%s (%zu bytes)\n", path, size);
    /* A copy of exactly `size` bytes, so that ASan/valgrind see reads past the end. */
    {
        uint8_t *exact = (uint8_t *)malloc(size ? size : 1);
        if (!exact) {
            free(data);
            return 0;
        }
        if (size)
            memcpy(exact, data, size);
        free(data);
        LLVMFuzzerTestOneInput(exact, size);
        free(exact);
    }
    return 1;
}

static int compare_names(const void *a, const void *b)
{
    return strcmp(*(char *const *)a, *(char *const *)b);
}

int main(int argc, char **argv)
{
    int i, ran = 0;
    for (i = 1; i < argc; i++) {
        struct stat info;
        if (stat(argv[i], &info) != 0) {
            fprintf(stderr, "cannot read %s\n", argv[i]);
            return 2;
        }
        if (S_ISDIR(info.st_mode)) {
            DIR *d = opendir(argv[i]);
            struct dirent *e;
            char **names = NULL;
            size_t count = 0, cap = 0, k;
            if (!d) {
                fprintf(stderr, "cannot list %s\n", argv[i]);
                return 2;
            }
            while ((e = readdir(d)) != NULL) {
                if (e->d_name[0] == '.')
                    continue;
                if (count == cap) {
                    cap = cap ? 2 * cap : 64;
                    names = (char **)realloc(names, cap * sizeof(char *));
                    if (!names)
                        return 2;
                }
                names[count] = (char *)malloc(strlen(argv[i]) + strlen(e->d_name) + 2);
                if (!names[count])
                    return 2;
                sprintf(names[count], "%s/%s", argv[i], e->d_name);
                count++;
            }
            closedir(d);
            if (count)
                qsort(names, count, sizeof(char *), compare_names);
            for (k = 0; k < count; k++) {
                if (stat(names[k], &info) == 0 && S_ISREG(info.st_mode)) {
                    if (!run_file(names[k]))
                        return 2;
                    ran++;
                }
                free(names[k]);
            }
            free(names);
        } else {
            if (!run_file(argv[i]))
                return 2;
            ran++;
        }
    }
    fprintf(stderr, "%d inputs replayed without failure\n", ran);
    return ran > 0 ? 0 : 1;
}
