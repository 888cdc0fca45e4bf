/*
 * machband.h: the C API of machband, a CPU rasterizer for lit triangle meshes.
 *
 * Build the library with the cargo feature `capi`, e.g. as a static library:
 *
 *     cargo rustc --release --lib --features capi --crate-type staticlib
 *     cc -I include app.c target/release/libmachband.a \
 *        -lgcc_s -lutil -lrt -lpthread -lm -ldl -lc -o app      (Linux)
 *
 * (`cargo rustc ... -- --print native-static-libs` prints the system libraries to link
 * on other platforms.) See docs/c-api.md for a complete program.
 *
 * Conventions:
 *  - Every function that can fail returns an int32_t status: MB_OK (0) or an MB_ERR_*
 *    code; then mb_last_error() gives a sentence that says what was wrong and what to
 *    change (naming the file, line, key or buffer). Nothing unwinds into C: a bug inside
 *    machband (a Rust panic) is returned as MB_ERR_PANIC.
 *  - The last-error message is per thread (like errno); successful calls leave it alone.
 *  - Handles (mb_scene, mb_renderer) are opaque, created by *_new / *_load / *_default
 *    into an out-pointer, freed by *_free (which accept NULL). On failure the out-pointer
 *    is not written.
 *  - Threads: an mb_renderer is used by one thread at a time (it holds the frame's
 *    buffers); an mb_scene may be rendered by several renderers on several threads at
 *    once, but mb_scene_set_size and mb_scene_free need it to be used by no other call.
 */
#ifndef MACHBAND_H
#define MACHBAND_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Status codes. */
#define MB_OK 0
#define MB_ERR_ARGUMENT 1 /* a null pointer, an unknown pixel format */
#define MB_ERR_SCENE 2    /* the scene file, a value in it, or a mesh file it names */
#define MB_ERR_IO 3       /* a file could not be read (the message names it) */
#define MB_ERR_SIZE 4     /* width, height, samples or triangles out of range */
#define MB_ERR_MEMORY 5   /* the frame's memory is not available */
#define MB_ERR_BUFFER 6   /* the pixel buffer does not fit the frame */
#define MB_ERR_THREADS 7  /* the render threads could not be started */
#define MB_ERR_PANIC 8    /* a bug in machband, caught at the boundary */
#define MB_ERR_OTHER 9

/* Pixel formats: 4 bytes a pixel, in the scene's output encoding (sRGB or direct),
 * alpha 255 everywhere. */
#define MB_RGBA8 0u /* bytes R, G, B, A */
#define MB_BGRA8 1u /* bytes B, G, R, A: a little-endian 0xAARRGGBB, what most window
                       surfaces take */

/* A scene, prepared for rendering (done at load and after a size change, not per frame). */
typedef struct MbScene mb_scene;
/* A renderer: its worker threads and its frame buffers (a repeated frame allocates
 * nothing). */
typedef struct MbRenderer mb_renderer;

/* Loads the scene file (TOML, docs/scene-format.md) at the NUL-terminated `path`; the
 * meshes it names are read relative to the file. MB_ERR_IO if it cannot be read,
 * MB_ERR_SCENE with file:line:column: key: message if it is not a valid scene. */
int32_t mb_scene_load(const char *path, mb_scene **out);

/* The built-in default scene (the one `machband render` draws without a file). */
int32_t mb_scene_default(mb_scene **out);

/* The scene's output size in pixels (its [output] width and height). */
int32_t mb_scene_size(const mb_scene *scene, uint32_t *width, uint32_t *height);

/* Changes the output size and prepares the scene again (MB_ERR_SIZE, scene unchanged,
 * if the renderer cannot take it). */
int32_t mb_scene_set_size(mb_scene *scene, uint32_t width, uint32_t height);

/* Frees a scene (NULL: nothing). */
void mb_scene_free(mb_scene *scene);

/* A renderer on `threads` worker threads of its own (0: one per core). */
int32_t mb_renderer_new(uint32_t threads, mb_renderer **out);

/* Frees a renderer and stops its threads (NULL: nothing). */
void mb_renderer_free(mb_renderer *renderer);

/* Renders one frame of `scene` into the caller's buffer `pixels` of `len` bytes:
 * `height` rows of `width` pixels (both must be the scene's size), each row starting
 * `stride` bytes after the one before (at least width * 4, a multiple of 4), pixels in
 * `format` (MB_RGBA8 or MB_BGRA8). The buffer needs (height - 1) * stride + width * 4
 * bytes; bytes between rows are not written. MB_ERR_BUFFER (nothing written) when it
 * does not fit. The same bytes as the Rust API's Renderer::render (Dest::rgba8 or
 * Dest::bgra8), whatever the thread count. */
int32_t mb_render(mb_renderer *renderer, const mb_scene *scene, uint8_t *pixels, size_t len,
                  uint32_t width, uint32_t height, size_t stride, uint32_t format);

/* The message of the last failed call on this thread, NUL-terminated UTF-8 ("" before
 * any failure); valid until the next failing call on this thread. Never NULL. */
const char *mb_last_error(void);

#ifdef __cplusplus
}
#endif

#endif /* MACHBAND_H */
