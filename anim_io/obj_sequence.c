/*
 * obj_sequence.c - animations as one OBJ file per frame: the reader's listing (every
 * *.obj of a directory, or a glob pattern, in natural order) and frame reading, whose
 * faces must equal the first frame's; and the writer of a directory of frames.
 */
#include "aio_internal.h"

#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <glob.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/types.h>
#include <unistd.h>

/* ---------------------------------------------------------------------------------
 * Reading
 * ------------------------------------------------------------------------------ */

static int add_file(stm_aio_reader *r, size_t *cap, const char *path)
{
    char *d;
    if (!stm_aio__reserve((void **)&r->files, cap, r->num_files + 1, sizeof *r->files))
        return 0;
    d = stm_aio__dup_string(path);
    if (!d)
        return 0;
    r->files[r->num_files++] = d;
    return 1;
}

/* Every non-hidden regular *.obj file of the directory r->path. */
static stm_aio_status list_directory(stm_aio_reader *r, size_t *cap, char *err,
                                     size_t err_size)
{
    DIR *d = opendir(r->path);
    struct dirent *de;
    size_t plen = strlen(r->path);
    int need_slash = plen > 0 && r->path[plen - 1] != '/';
    if (!d)
        return stm_aio__fail(STM_AIO_ERROR_IO, err, err_size, "cannot list %s: %s",
                             r->path, strerror(errno));
    while ((de = readdir(d)) != NULL) {
        char *full;
        size_t nlen;
        struct stat fsb;
        if (de->d_name[0] == '.' || !stm_aio_ends_with_ci(de->d_name, ".obj"))
            continue;
        nlen = strlen(de->d_name);
        full = (char *)malloc(plen + 1 + nlen + 1);
        if (!full) {
            closedir(d);
            return stm_aio__fail(STM_AIO_ERROR_OUT_OF_MEMORY, err, err_size,
                                 "out of memory");
        }
        memcpy(full, r->path, plen);
        if (need_slash)
            full[plen] = '/';
        memcpy(full + plen + (need_slash ? 1 : 0), de->d_name, nlen + 1);
        if (stat(full, &fsb) != 0 || !S_ISREG(fsb.st_mode)) {
            free(full);
            continue;
        }
        if (!add_file(r, cap, full)) {
            free(full);
            closedir(d);
            return stm_aio__fail(STM_AIO_ERROR_OUT_OF_MEMORY, err, err_size,
                                 "out of memory");
        }
        free(full);
    }
    closedir(d);
    if (r->num_files == 0)
        return stm_aio__fail(STM_AIO_ERROR_IO, err, err_size,
                             "no .obj file in directory %s", r->path);
    return STM_AIO_OK;
}

/* The files (not directories) matching the glob(3) pattern r->path. */
static stm_aio_status list_glob(stm_aio_reader *r, size_t *cap, char *err,
                                size_t err_size)
{
    glob_t g;
    size_t i;
    int rc = glob(r->path, 0, NULL, &g);
    if (rc == GLOB_NOMATCH)
        return stm_aio__fail(STM_AIO_ERROR_IO, err, err_size, "no file matches %s",
                             r->path);
    if (rc != 0) {
        if (rc != GLOB_NOSPACE)
            globfree(&g);
        return stm_aio__fail(rc == GLOB_NOSPACE ? STM_AIO_ERROR_OUT_OF_MEMORY
                                                : STM_AIO_ERROR_IO,
                             err, err_size, "cannot expand the pattern %s", r->path);
    }
    for (i = 0; i < g.gl_pathc; ++i) {
        struct stat fsb;
        if (stat(g.gl_pathv[i], &fsb) == 0 && S_ISDIR(fsb.st_mode))
            continue;
        if (!add_file(r, cap, g.gl_pathv[i])) {
            globfree(&g);
            return stm_aio__fail(STM_AIO_ERROR_OUT_OF_MEMORY, err, err_size,
                                 "out of memory");
        }
    }
    globfree(&g);
    if (r->num_files == 0)
        return stm_aio__fail(STM_AIO_ERROR_IO, err, err_size, "no file matches %s",
                             r->path);
    return STM_AIO_OK;
}

/* The frames of r->path, in natural order: a directory, an existing file (one frame,
 * even if its name has glob characters), or a glob pattern. */
static stm_aio_status list_obj_files(stm_aio_reader *r, char *err, size_t err_size)
{
    struct stat sb;
    size_t cap = 0;
    stm_aio_status st = STM_AIO_OK;
    if (stat(r->path, &sb) == 0 && S_ISDIR(sb.st_mode)) {
        st = list_directory(r, &cap, err, err_size);
    } else if (stat(r->path, &sb) == 0 && !S_ISDIR(sb.st_mode)) {
        if (!add_file(r, &cap, r->path))
            return stm_aio__fail(STM_AIO_ERROR_OUT_OF_MEMORY, err, err_size,
                                 "out of memory");
    } else if (stm_aio__has_glob_chars(r->path)) {
        st = list_glob(r, &cap, err, err_size);
    } else {
        return stm_aio__fail(STM_AIO_ERROR_IO, err, err_size, "cannot open %s: %s",
                             r->path, strerror(ENOENT));
    }
    if (st != STM_AIO_OK)
        return st;
    stm_aio__sort_natural(r->files, r->num_files);
    return STM_AIO_OK;
}

stm_aio_status stm_aio__open_obj_sequence(stm_aio_reader *r, char *err, size_t err_size)
{
    stm_aio_status st = list_obj_files(r, err, err_size);
    if (st != STM_AIO_OK)
        return st;
    st = stm_aio_read_obj(r->files[0], &r->mesh, err, err_size);
    if (st != STM_AIO_OK)
        return st;
    r->num_vertices = r->mesh.num_vertices;
    r->num_frames = r->num_files;
    return STM_AIO_OK;
}

/* Compare the cells of an OBJ frame with those of the first frame. */
static stm_aio_status compare_cells(const stm_aio_reader *r, const stm_aio_mesh *m,
                                    const char *file, char *err, size_t err_size)
{
    const stm_aio_mesh *f0 = &r->mesh;
    size_t c;
    if (m->num_vertices != f0->num_vertices)
        return stm_aio__fail(STM_AIO_ERROR_MISMATCH, err, err_size,
                             "%s: %lu vertices, but the first frame %s has %lu", file,
                             (unsigned long)m->num_vertices, r->files[0],
                             (unsigned long)f0->num_vertices);
    if (m->num_cells != f0->num_cells)
        return stm_aio__fail(STM_AIO_ERROR_MISMATCH, err, err_size,
                             "%s: %lu faces, but the first frame %s has %lu", file,
                             (unsigned long)m->num_cells, r->files[0],
                             (unsigned long)f0->num_cells);
    for (c = 0; c < m->num_cells; ++c) {
        uint32_t a0 = f0->cell_offsets[c], a1 = f0->cell_offsets[c + 1];
        uint32_t b0 = m->cell_offsets[c], b1 = m->cell_offsets[c + 1];
        if (a1 - a0 != b1 - b0 ||
            memcmp(f0->connectivity + a0, m->connectivity + b0,
                   (size_t)(a1 - a0) * sizeof(uint32_t)) != 0)
            return stm_aio__fail(STM_AIO_ERROR_MISMATCH, err, err_size,
                                 "%s: face %lu differs from the first frame %s (the "
                                 "faces must be the same in every frame)", file,
                                 (unsigned long)c, r->files[0]);
    }
    return STM_AIO_OK;
}

stm_aio_status stm_aio__read_obj_frames(stm_aio_reader *r, float *xyz, size_t count,
                                        char *err, size_t err_size)
{
    size_t i, n = (size_t)r->num_vertices * 3;
    for (i = 0; i < count; ++i) {
        uint64_t frame = r->next;
        const char *file = r->files[frame];
        if (frame == 0) {
            memcpy(xyz + i * n, r->mesh.positions, n * sizeof(float));
        } else {
            stm_aio_mesh m;
            stm_aio_status st = stm_aio_read_obj(file, &m, err, err_size);
            if (st != STM_AIO_OK)
                return st;
            st = compare_cells(r, &m, file, err, err_size);
            if (st == STM_AIO_OK)
                memcpy(xyz + i * n, m.positions, n * sizeof(float));
            stm_aio_mesh_free(&m);
            if (st != STM_AIO_OK)
                return st;
        }
        r->next++;
    }
    return STM_AIO_OK;
}

/* ---------------------------------------------------------------------------------
 * Directory of OBJ frames
 * ------------------------------------------------------------------------------ */

struct stm_aio_obj_dir_writer {
    char *dir;
    char *tmpdir;
    uint32_t num_vertices;
    char *faces;
    size_t faces_len;
    uint64_t first_index;
    uint64_t next_index;
    int failed;
};

/* Remove the files of a directory we created, then the directory. */
static void remove_tree_flat(const char *dir)
{
    DIR *d = opendir(dir);
    if (d) {
        struct dirent *de;
        size_t dlen = strlen(dir);
        while ((de = readdir(d)) != NULL) {
            char *full;
            if (strcmp(de->d_name, ".") == 0 || strcmp(de->d_name, "..") == 0)
                continue;
            full = (char *)malloc(dlen + 1 + strlen(de->d_name) + 1);
            if (!full)
                continue;
            memcpy(full, dir, dlen);
            full[dlen] = '/';
            strcpy(full + dlen + 1, de->d_name);
            remove(full);
            free(full);
        }
        closedir(d);
    }
    rmdir(dir);
}

static void obj_dir_writer_destroy(stm_aio_obj_dir_writer *w, int remove_tmp)
{
    if (remove_tmp && w->tmpdir)
        remove_tree_flat(w->tmpdir);
    free(w->dir);
    free(w->tmpdir);
    free(w->faces);
    free(w);
}

void stm_aio_obj_dir_writer_abort(stm_aio_obj_dir_writer *w)
{
    if (w)
        obj_dir_writer_destroy(w, 1);
}

const char *stm_aio_obj_dir_writer_temporary_path(const stm_aio_obj_dir_writer *w)
{
    return w ? w->tmpdir : NULL;
}

/* "DIR/frame_%05llu.obj" into out (of `size` bytes), by hand: no stdio, so that the
 * signal-safe removal below can use it.  0 if it does not fit. */
static int frame_file_name(char *out, size_t size, const char *dir, uint64_t index)
{
    static const char stem[] = "/frame_";
    char digits[24];
    size_t nd = 0, len = strlen(dir), k;
    do {
        digits[nd++] = (char)('0' + (int)(index % 10));
        index /= 10;
    } while (index);
    while (nd < 5)
        digits[nd++] = '0';
    if (len + (sizeof stem - 1) + nd + 5 > size)
        return 0;
    memcpy(out, dir, len);
    memcpy(out + len, stem, sizeof stem - 1);
    len += sizeof stem - 1;
    for (k = 0; k < nd; ++k)
        out[len++] = digits[nd - 1 - k];
    memcpy(out + len, ".obj", 5);
    return 1;
}

void stm_aio_obj_dir_writer_remove_temporary(const stm_aio_obj_dir_writer *w)
{
    char name[4096 + 64];
    uint64_t i;
    if (!w || !w->tmpdir)
        return;
    /* The frames are written one after the other from first_index: every file up to
     * the first name that does not exist (the one being written included). */
    for (i = w->first_index; frame_file_name(name, sizeof name, w->tmpdir, i); ++i)
        if (unlink(name) != 0 && errno == ENOENT)
            break;
    rmdir(w->tmpdir);
}

static int dir_is_empty(const char *dir)
{
    DIR *d = opendir(dir);
    struct dirent *de;
    int empty = 1;
    if (!d)
        return 0;
    while ((de = readdir(d)) != NULL)
        if (strcmp(de->d_name, ".") != 0 && strcmp(de->d_name, "..") != 0) {
            empty = 0;
            break;
        }
    closedir(d);
    return empty;
}

stm_aio_status stm_aio_obj_dir_writer_open(stm_aio_obj_dir_writer **out, const char *dir,
                                           uint32_t num_vertices, size_t num_cells,
                                           const uint8_t *cell_types,
                                           const uint32_t *cell_offsets,
                                           const uint32_t *connectivity,
                                           uint64_t first_index, char *err,
                                           size_t err_size)
{
    stm_aio_obj_dir_writer *w;
    struct stat sb;
    stm_aio_status st;
    size_t len;
    unsigned attempt;
    int e = 0;
    if (!out)
        return stm_aio__fail(STM_AIO_ERROR_INVALID_ARGUMENT, err, err_size,
                             "out is NULL");
    *out = NULL;
    if (!dir || !*dir || num_vertices == 0)
        return stm_aio__fail(STM_AIO_ERROR_INVALID_ARGUMENT, err, err_size,
                             "OBJ directory writer: empty path or no vertex");
    w = (stm_aio_obj_dir_writer *)calloc(1, sizeof *w);
    if (!w || !(w->dir = stm_aio__dup_string(dir))) {
        free(w);
        return stm_aio__fail(STM_AIO_ERROR_OUT_OF_MEMORY, err, err_size, "out of memory");
    }
    len = strlen(w->dir);
    while (len > 1 && w->dir[len - 1] == '/')
        w->dir[--len] = '\0';
    /* lstat: the final rename cannot put a directory in place of a symbolic link, so
     * one at DIR is refused now rather than after every frame is written. */
    if (lstat(w->dir, &sb) == 0) {
        if (S_ISLNK(sb.st_mode)) {
            st = stm_aio__fail(STM_AIO_ERROR_IO, err, err_size,
                               "%s is a symbolic link (give the directory it points to)",
                               w->dir);
            obj_dir_writer_destroy(w, 0);
            return st;
        }
        if (!S_ISDIR(sb.st_mode)) {
            st = stm_aio__fail(STM_AIO_ERROR_IO, err, err_size,
                               "%s exists and is not a directory", w->dir);
            obj_dir_writer_destroy(w, 0);
            return st;
        }
        if (!dir_is_empty(w->dir)) {
            st = stm_aio__fail(STM_AIO_ERROR_IO, err, err_size,
                               "%s exists and is not empty (refusing to mix frames)",
                               w->dir);
            obj_dir_writer_destroy(w, 0);
            return st;
        }
    }
    st = stm_aio__cells_to_obj_text(num_vertices, num_cells, cell_types, cell_offsets,
                                    connectivity, &w->faces, &w->faces_len, err,
                                    err_size);
    if (st != STM_AIO_OK) {
        obj_dir_writer_destroy(w, 0);
        return st;
    }
    w->tmpdir = (char *)malloc(len + 32);
    if (!w->tmpdir) {
        obj_dir_writer_destroy(w, 0);
        return stm_aio__fail(STM_AIO_ERROR_OUT_OF_MEMORY, err, err_size, "out of memory");
    }
    /* A directory of this writer's own: mkdir() creates it exclusively and never
     * through a symbolic link; a name that exists is another writer's. */
    for (attempt = 0; attempt < 64; ++attempt) {
        stm_aio__temporary_name(w->tmpdir, len + 32, w->dir, w->tmpdir, attempt);
        if (mkdir(w->tmpdir, 0777) == 0) {
            e = 0;
            break;
        }
        e = errno;
        if (e != EEXIST)
            break;
    }
    if (e != 0) {
        st = stm_aio__fail(STM_AIO_ERROR_IO, err, err_size, "cannot create directory %s: %s",
                           w->tmpdir, strerror(e));
        free(w->tmpdir);
        w->tmpdir = NULL;
        obj_dir_writer_destroy(w, 0);
        return st;
    }
    w->num_vertices = num_vertices;
    w->first_index = first_index;
    w->next_index = first_index;
    *out = w;
    stm_aio__clear_err(err, err_size);
    return STM_AIO_OK;
}

/* One frame file in the temporary directory: created exclusively, synced. */
static stm_aio_status write_frame_file(stm_aio_obj_dir_writer *w, const char *file,
                                       const float *xyz, char *err, size_t err_size)
{
    stm_aio_status st;
    FILE *fp;
    int fd = open(file, O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0666);
    if (fd < 0)
        return stm_aio__fail(STM_AIO_ERROR_IO, err, err_size, "cannot create %s: %s", file,
                             strerror(errno));
    fp = fdopen(fd, "wb");
    if (!fp) {
        st = stm_aio__fail(STM_AIO_ERROR_IO, err, err_size, "cannot create %s: %s", file,
                           strerror(errno));
        close(fd);
        unlink(file);
        return st;
    }
    st = stm_aio__write_obj_text(fp, file, w->num_vertices, xyz, w->faces, w->faces_len,
                                 STM_AIO_OBJ_MAX_BYTES, err, err_size);
    if (st != STM_AIO_OK) {
        fclose(fp);
        unlink(file);
        return st;
    }
    /* Synced now, so that the directory renamed at close holds only complete files. */
    if (stm_aio__close_synced(fp) != 0) {
        st = stm_aio__fail(STM_AIO_ERROR_IO, err, err_size, "cannot write %s: %s", file,
                           strerror(errno));
        unlink(file);
        return st;
    }
    return STM_AIO_OK;
}

stm_aio_status stm_aio_obj_dir_writer_write(stm_aio_obj_dir_writer *w, const float *xyz,
                                            size_t num_frames, char *err, size_t err_size)
{
    size_t f, n, file_size;
    char *file;
    if (!w || (!xyz && num_frames > 0))
        return stm_aio__fail(STM_AIO_ERROR_INVALID_ARGUMENT, err, err_size,
                             "OBJ directory writer: NULL writer or frames");
    if (w->failed)
        return stm_aio__fail(STM_AIO_ERROR_INVALID_ARGUMENT, err, err_size,
                             "OBJ directory writer: an earlier write failed");
    n = (size_t)w->num_vertices * 3;
    file_size = strlen(w->tmpdir) + 48;
    file = (char *)malloc(file_size);
    if (!file)
        return stm_aio__fail(STM_AIO_ERROR_OUT_OF_MEMORY, err, err_size, "out of memory");
    for (f = 0; f < num_frames; ++f) {
        stm_aio_status st = stm_aio__check_finite_frame(xyz + f * n, w->num_vertices,
                                                        w->next_index, err, err_size);
        if (st == STM_AIO_OK) {
            frame_file_name(file, file_size, w->tmpdir, w->next_index);
            st = write_frame_file(w, file, xyz + f * n, err, err_size);
        }
        if (st != STM_AIO_OK) {
            w->failed = 1;
            free(file);
            return st;
        }
        w->next_index++;
    }
    free(file);
    stm_aio__clear_err(err, err_size);
    return STM_AIO_OK;
}

stm_aio_status stm_aio_obj_dir_writer_close(stm_aio_obj_dir_writer *w, char *err,
                                            size_t err_size)
{
    stm_aio_status st;
    int fd;
    if (!w)
        return stm_aio__fail(STM_AIO_ERROR_INVALID_ARGUMENT, err, err_size,
                             "writer is NULL");
    if (w->failed) {
        st = stm_aio__fail(STM_AIO_ERROR_INVALID_ARGUMENT, err, err_size,
                           "OBJ directory writer: an earlier write failed; %s removed",
                           w->tmpdir);
        obj_dir_writer_destroy(w, 1);
        return st;
    }
    /* The directory's entries on disk before it is renamed (best effort, as for any
     * folder), then the rename itself. */
    fd = open(w->tmpdir, O_RDONLY | O_CLOEXEC);
    if (fd >= 0) {
        (void)fsync(fd);
        close(fd);
    }
    if (rename(w->tmpdir, w->dir) != 0) {
        st = stm_aio__fail(STM_AIO_ERROR_IO, err, err_size, "cannot rename %s to %s: %s",
                           w->tmpdir, w->dir, strerror(errno));
        obj_dir_writer_destroy(w, 1);
        return st;
    }
    stm_aio__sync_folder_of(w->dir);
    obj_dir_writer_destroy(w, 0);
    stm_aio__clear_err(err, err_size);
    return STM_AIO_OK;
}
