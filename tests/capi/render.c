/*
 * The C API as a C program meets it (run by tests/capi.rs):
 *   render OUT_DIR SCENE_FILE BAD_SCENE_FILE
 * renders the default scene at 200x120 into its own buffers (RGBA8 and BGRA8, rows
 * padded by 12 bytes) and SCENE_FILE at 150x70 (RGBA8, packed), writes the pixels
 * (packed rows) to OUT_DIR/default_rgba.raw, default_bgra.raw and file_rgba.raw for the
 * test to compare with the Rust API's bytes, then checks the error paths: each failing
 * call's status and message are printed as "NAME: STATUS: MESSAGE". Exits 1 when a check
 * fails, 0 otherwise.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "machband.h"

static int failures = 0;

#define CHECK(cond, ...)                                                                 \
    do {                                                                                 \
        if (!(cond)) {                                                                   \
            printf("FAILED (%s:%d): ", __FILE__, __LINE__);                              \
            printf(__VA_ARGS__);                                                         \
            printf("\n");                                                                \
            failures++;                                                                  \
        }                                                                                \
    } while (0)

/* Calls that must succeed: on failure, report and stop. */
#define MUST(call)                                                                       \
    do {                                                                                 \
        int32_t st_ = (call);                                                            \
        if (st_ != MB_OK) {                                                              \
            printf("FAILED (%s:%d): %s: %d: %s\n", __FILE__, __LINE__, #call, st_,       \
                   mb_last_error());                                                     \
            exit(1);                                                                     \
        }                                                                                \
    } while (0)

/* A call that must fail with `want`: prints its status and message. */
static void expect(const char *name, int32_t got, int32_t want) {
    printf("%s: %d: %s\n", name, got, mb_last_error());
    CHECK(got == want, "%s: status %d, expected %d", name, got, want);
}

/* Writes `h` rows of `w` pixels, `stride` bytes apart, to OUT_DIR/name, packed. */
static void write_rows(const char *dir, const char *name, const uint8_t *px, uint32_t w,
                       uint32_t h, size_t stride) {
    char path[4096];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    FILE *f = fopen(path, "wb");
    if (!f) {
        printf("FAILED: cannot write %s\n", path);
        exit(1);
    }
    for (uint32_t y = 0; y < h; y++) {
        fwrite(px + y * stride, 4, w, f);
    }
    fclose(f);
}

/* A buffer of `len` bytes, every one 0xa5. */
static uint8_t *filled(size_t len) {
    uint8_t *p = malloc(len);
    if (!p) {
        exit(1);
    }
    memset(p, 0xa5, len);
    return p;
}

/* How many of the `len` bytes at `p` are not 0xa5. */
static size_t written(const uint8_t *p, size_t len) {
    size_t n = 0;
    for (size_t i = 0; i < len; i++) {
        n += p[i] != 0xa5;
    }
    return n;
}

int main(int argc, char **argv) {
    if (argc != 4) {
        fprintf(stderr, "usage: %s OUT_DIR SCENE_FILE BAD_SCENE_FILE\n", argv[0]);
        return 2;
    }
    const char *dir = argv[1];
    mb_renderer *r = NULL;
    MUST(mb_renderer_new(2, &r));

    /* The default scene into padded RGBA8 and BGRA8 rows. */
    mb_scene *s = NULL;
    MUST(mb_scene_default(&s));
    MUST(mb_scene_set_size(s, 200, 120));
    uint32_t w = 0, h = 0;
    MUST(mb_scene_size(s, &w, &h));
    CHECK(w == 200 && h == 120, "mb_scene_size gave %ux%u", w, h);
    size_t stride = (size_t)w * 4 + 12;
    size_t len = (h - 1) * stride + (size_t)w * 4; /* no padding after the last row */
    const uint32_t formats[2] = {MB_RGBA8, MB_BGRA8};
    const char *names[2] = {"default_rgba.raw", "default_bgra.raw"};
    for (int k = 0; k < 2; k++) {
        uint8_t *px = filled(len);
        MUST(mb_render(r, s, px, len, w, h, stride, formats[k]));
        for (uint32_t y = 0; y + 1 < h; y++) {
            CHECK(written(px + y * stride + w * 4, 12) == 0, "%s: row %u's padding written",
                  names[k], y);
        }
        write_rows(dir, names[k], px, w, h, stride);
        free(px);
    }

    /* A scene file, packed RGBA8. */
    mb_scene *f = NULL;
    MUST(mb_scene_load(argv[2], &f));
    MUST(mb_scene_set_size(f, 150, 70));
    uint8_t *fp = filled(150 * 70 * 4);
    MUST(mb_render(r, f, fp, 150 * 70 * 4, 150, 70, 150 * 4, MB_RGBA8));
    write_rows(dir, "file_rgba.raw", fp, 150, 70, 150 * 4);
    free(fp);

    /* Bad input: a status and a message, never a crash; refused buffers untouched. */
    mb_scene *none = (mb_scene *)&failures; /* a sentinel: must stay as it is */
    expect("missing file", mb_scene_load("/nonexistent/machband-capi.toml", &none), MB_ERR_IO);
    CHECK(none == (mb_scene *)&failures, "a failed load wrote its out-pointer");
    expect("bad scene", mb_scene_load(argv[3], &none), MB_ERR_SCENE);
    expect("null path", mb_scene_load(NULL, &none), MB_ERR_ARGUMENT);
    expect("null out", mb_scene_default(NULL), MB_ERR_ARGUMENT);
    uint8_t *px = filled(len);
    expect("short stride", mb_render(r, s, px, len, w, h, (size_t)w * 4 - 4, MB_RGBA8),
           MB_ERR_BUFFER);
    expect("short buffer", mb_render(r, s, px, len - 1, w, h, stride, MB_RGBA8), MB_ERR_BUFFER);
    expect("wrong size", mb_render(r, s, px, len, w - 1, h, stride, MB_RGBA8), MB_ERR_BUFFER);
    expect("bad format", mb_render(r, s, px, len, w, h, stride, 7), MB_ERR_ARGUMENT);
    expect("null scene", mb_render(r, NULL, px, len, w, h, stride, MB_RGBA8), MB_ERR_ARGUMENT);
    expect("null pixels", mb_render(r, s, NULL, len, w, h, stride, MB_RGBA8), MB_ERR_ARGUMENT);
    CHECK(written(px, len) == 0, "a refused buffer was written");
    expect("zero width", mb_scene_set_size(s, 0, 120), MB_ERR_SIZE);
    MUST(mb_scene_size(s, &w, &h));
    CHECK(w == 200 && h == 120, "a refused size changed the scene to %ux%u", w, h);
    /* A successful call leaves the last message. */
    const char *before = mb_last_error();
    char kept[256];
    snprintf(kept, sizeof kept, "%s", before);
    MUST(mb_render(r, s, px, len, w, h, stride, MB_BGRA8));
    CHECK(strcmp(kept, mb_last_error()) == 0, "a successful call changed the last error");
    free(px);

    mb_scene_free(NULL);
    mb_renderer_free(NULL);
    mb_scene_free(f);
    mb_scene_free(s);
    mb_renderer_free(r);
    printf("%d failures\n", failures);
    return failures == 0 ? 0 : 1;
}
