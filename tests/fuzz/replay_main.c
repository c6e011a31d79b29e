/* Plain replay of fuzz inputs (no libFuzzer): runs LLVMFuzzerTestOneInput once on every file
 * named, and on every file of every folder named (sorted; names starting with '.' and README*
 * skipped); "-o PATH" names a path that may be missing (a target's regressions/ folder before
 * its first finding). A finding aborts (the harness's invariant check or a sanitizer) with the
 * input's path printed just before. Exit 0 when every input ran; 2 on a usage error, a missing
 * path, or when no input was found (a wrong folder is not a pass). Works with any C99
 * compiler on a POSIX host. */
#include <dirent.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static unsigned long g_inputs;

static int run_file(const char *path)
{
    FILE *f = fopen(path, "rb");
    uint8_t *buf;
    long n;
    size_t got;
    if (f == NULL) {
        fprintf(stderr, "replay: cannot open %s\n", path);
        return -1;
    }
    if (fseek(f, 0, SEEK_END) != 0 || (n = ftell(f)) < 0 || fseek(f, 0, SEEK_SET) != 0) {
        fprintf(stderr, "replay: cannot read %s\n", path);
        fclose(f);
        return -1;
    }
    /* a copy of exactly the file's size, so that a read past the end is caught by ASan */
    buf = (uint8_t *)malloc(n > 0 ? (size_t)n : 1u);
    if (buf == NULL) {
        fclose(f);
        return -1;
    }
    got = fread(buf, 1u, (size_t)n, f);
    fclose(f);
    if (got != (size_t)n) {
        fprintf(stderr, "replay: short read of %s\n", path);
        free(buf);
        return -1;
    }
    printf("replay %s (%ld bytes)\n", path, n);
    fflush(stdout);
    (void)LLVMFuzzerTestOneInput(buf, got);
    free(buf);
    g_inputs++;
    return 0;
}

static int cmp_names(const void *a, const void *b)
{
    return strcmp(*(char *const *)a, *(char *const *)b);
}

static int run_dir(const char *dir)
{
    DIR *d = opendir(dir);
    struct dirent *e;
    char **names = NULL;
    size_t n = 0u, cap = 0u, i;
    int rc = 0;
    if (d == NULL) {
        fprintf(stderr, "replay: cannot open folder %s\n", dir);
        return -1;
    }
    while ((e = readdir(d)) != NULL) {
        if (e->d_name[0] == '.' || strncmp(e->d_name, "README", 6u) == 0) {
            continue;
        }
        if (n == cap) {
            char **more;
            cap = cap ? 2u * cap : 64u;
            more = (char **)realloc(names, cap * sizeof *names);
            if (more == NULL) {
                rc = -1;
                break;
            }
            names = more;
        }
        names[n] = (char *)malloc(strlen(dir) + strlen(e->d_name) + 2u);
        if (names[n] == NULL) {
            rc = -1;
            break;
        }
        sprintf(names[n], "%s/%s", dir, e->d_name);
        n++;
    }
    closedir(d);
    if (n > 0u) {
        qsort(names, n, sizeof *names, cmp_names);
    }
    for (i = 0u; i < n; ++i) {
        struct stat st;
        if (rc == 0 && stat(names[i], &st) == 0 && S_ISREG(st.st_mode)) {
            rc = run_file(names[i]);
        }
        free(names[i]);
    }
    free(names);
    return rc;
}

int main(int argc, char **argv)
{
    int i;
    if (argc < 2) {
        fprintf(stderr, "usage: %s [-o] FILE|FOLDER...\n", argv[0]);
        return 2;
    }
    for (i = 1; i < argc; ++i) {
        struct stat st;
        int rc, optional = 0;
        if (strcmp(argv[i], "-o") == 0 && i + 1 < argc) {
            optional = 1;
            ++i;
        }
        if (stat(argv[i], &st) != 0) {
            if (optional) {
                printf("replay: %s (optional) is not there\n", argv[i]);
                continue;
            }
            fprintf(stderr, "replay: %s does not exist\n", argv[i]);
            return 2;
        }
        rc = S_ISDIR(st.st_mode) ? run_dir(argv[i]) : run_file(argv[i]);
        if (rc != 0) {
            return 2;
        }
    }
    if (g_inputs == 0u) {
        fprintf(stderr, "replay: no input found in the paths given\n");
        return 2;
    }
    printf("replayed %lu inputs: no finding\n", g_inputs);
    return 0;
}
