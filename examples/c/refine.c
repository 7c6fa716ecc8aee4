/*
 * refine: one frame through dgor-gpu's C API, from raw float files to raw float files.
 *
 *   refine [--inverse] [--precision f32|f16] [--weights FILE] [--adapter NAME] WIDTH HEIGHT
 *          RGB DISP DEPTH OUT_DISP [OUT_OCCLUSION [OUT_INVERSE_DEPTH]]
 *
 * Every file is raw little-endian float32, row-major: RGB holds WIDTH*HEIGHT*3 interleaved
 * values in [0, 1], the others WIDTH*HEIGHT values. --inverse says DEPTH holds inverse depth.
 * --precision f16 runs the OPM in f16 where the adapter can (else f32, with the CLI's warning).
 * Exit status: 0 on success, 2 for usage and input errors, 1 for device errors (dgor_refine's
 * status), with one line on stderr that says what went wrong.
 *
 * Written in the common subset of C and C++: refine_cxx.cpp compiles this file as C++.
 */
#include <dgor_gpu.h>

#include <errno.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define EXIT_INPUT 2

static void usage(void) {
    fprintf(stderr,
            "usage: refine [--inverse] [--precision f32|f16] [--weights FILE] [--adapter NAME] "
            "WIDTH HEIGHT RGB DISP DEPTH OUT_DISP [OUT_OCCLUSION [OUT_INVERSE_DEPTH]]\n"
            "  files are raw little-endian float32, row-major (RGB interleaved, 3 per pixel)\n");
}

/* Parses a frame side: a whole number from 1 to 65535. */
static int parse_side(const char *text, const char *what, uint32_t *out) {
    char *end = NULL;
    unsigned long value;
    errno = 0;
    value = strtoul(text, &end, 10);
    if (errno != 0 || end == text || *end != '\0' || text[0] == '-' || value < 1 ||
        value > 65535) {
        fprintf(stderr, "error: %s %s: expected a whole number from 1 to 65535\n", what, text);
        return 0;
    }
    *out = (uint32_t)value;
    return 1;
}

static int host_is_little_endian(void) {
    const uint32_t one = 1;
    unsigned char first;
    memcpy(&first, &one, 1);
    return first == 1;
}

/* Swaps each float's bytes on a big-endian host, so files stay little-endian. */
static void to_or_from_little_endian(float *values, size_t count) {
    size_t i;
    if (host_is_little_endian()) {
        return;
    }
    for (i = 0; i < count; i++) {
        unsigned char b[4], t;
        memcpy(b, &values[i], 4);
        t = b[0], b[0] = b[3], b[3] = t;
        t = b[1], b[1] = b[2], b[2] = t;
        memcpy(&values[i], b, 4);
    }
}

/* Reads exactly `count` floats from `path`; NULL (after a message) on any mismatch. */
static float *read_floats(const char *path, size_t count) {
    FILE *file = fopen(path, "rb");
    float *values;
    long size;
    if (file == NULL) {
        fprintf(stderr, "error: %s: %s\n", path, strerror(errno));
        return NULL;
    }
    if (fseek(file, 0, SEEK_END) != 0 || (size = ftell(file)) < 0 || fseek(file, 0, SEEK_SET) != 0) {
        fprintf(stderr, "error: %s: cannot determine its size\n", path);
        fclose(file);
        return NULL;
    }
    if ((unsigned long)size != (unsigned long)(count * sizeof(float))) {
        fprintf(stderr, "error: %s: %ld bytes, expected %lu (%lu float32 values)\n", path, size,
                (unsigned long)(count * sizeof(float)), (unsigned long)count);
        fclose(file);
        return NULL;
    }
    values = (float *)malloc(count * sizeof(float));
    if (values == NULL) {
        fprintf(stderr, "error: out of memory reading %s\n", path);
        fclose(file);
        return NULL;
    }
    if (fread(values, sizeof(float), count, file) != count) {
        fprintf(stderr, "error: %s: short read\n", path);
        free(values);
        fclose(file);
        return NULL;
    }
    fclose(file);
    to_or_from_little_endian(values, count);
    return values;
}

/* Writes `count` floats to `path` (converted to little-endian in place); 0 after a message. */
static int write_floats(const char *path, float *values, size_t count) {
    FILE *file = fopen(path, "wb");
    int ok;
    if (file == NULL) {
        fprintf(stderr, "error: %s: %s\n", path, strerror(errno));
        return 0;
    }
    to_or_from_little_endian(values, count);
    ok = fwrite(values, sizeof(float), count, file) == count;
    ok = (fclose(file) == 0) && ok;
    if (!ok) {
        fprintf(stderr, "error: %s: write failed\n", path);
    }
    return ok;
}

int main(int argc, char **argv) {
    const char *weights = NULL, *adapter = NULL;
    const char *positional[8];
    int npositional = 0, depth_kind = DGOR_DEPTH, precision = DGOR_PRECISION_F32;
    int status = EXIT_INPUT, i;
    uint32_t width, height;
    size_t pixels;
    float *rgb = NULL, *disparity = NULL, *depth = NULL, *outputs[3] = {NULL, NULL, NULL};
    int noutputs;
    DgorRefiner *refiner = NULL;

    for (i = 1; i < argc; i++) {
        if (strcmp(argv[i], "--inverse") == 0) {
            depth_kind = DGOR_INVERSE_DEPTH;
        } else if (strcmp(argv[i], "--precision") == 0 && i + 1 < argc) {
            i++;
            if (strcmp(argv[i], "f32") == 0) {
                precision = DGOR_PRECISION_F32;
            } else if (strcmp(argv[i], "f16") == 0) {
                precision = DGOR_PRECISION_F16;
            } else {
                fprintf(stderr, "error: --precision %s: expected f32 or f16\n", argv[i]);
                return EXIT_INPUT;
            }
        } else if (strcmp(argv[i], "--weights") == 0 && i + 1 < argc) {
            weights = argv[++i];
        } else if (strcmp(argv[i], "--adapter") == 0 && i + 1 < argc) {
            adapter = argv[++i];
        } else if (strcmp(argv[i], "--help") == 0 || strcmp(argv[i], "-h") == 0) {
            usage();
            return 0;
        } else if (argv[i][0] == '-' && argv[i][1] == '-') {
            fprintf(stderr, "error: unknown or incomplete option %s\n", argv[i]);
            usage();
            return EXIT_INPUT;
        } else if (npositional < 8) {
            positional[npositional++] = argv[i];
        } else {
            fprintf(stderr, "error: too many arguments\n");
            usage();
            return EXIT_INPUT;
        }
    }
    if (npositional < 6) {
        fprintf(stderr, "error: expected at least 6 arguments, got %d\n", npositional);
        usage();
        return EXIT_INPUT;
    }
    if (!parse_side(positional[0], "WIDTH", &width) ||
        !parse_side(positional[1], "HEIGHT", &height)) {
        return EXIT_INPUT;
    }
    pixels = (size_t)width * (size_t)height; /* at most 65535^2: no overflow */
    noutputs = npositional - 5;

    rgb = read_floats(positional[2], pixels * 3);
    disparity = rgb ? read_floats(positional[3], pixels) : NULL;
    depth = disparity ? read_floats(positional[4], pixels) : NULL;
    if (depth == NULL) {
        goto done;
    }
    for (i = 0; i < noutputs; i++) {
        outputs[i] = (float *)malloc(pixels * sizeof(float));
        if (outputs[i] == NULL) {
            fprintf(stderr, "error: out of memory\n");
            goto done;
        }
    }

    /* As the CLI: a shader cache per lavapipe vector width (before the first refiner). */
    dgor_isolate_shader_cache();
    refiner = dgor_refiner_new_with_precision(weights, adapter, precision);
    if (refiner == NULL) {
        fprintf(stderr, "error: %s\n", dgor_last_error());
        status = dgor_last_status(); /* 2: bad weights, 1: no adapter or a device failure */
        goto done;
    }
    if (dgor_refiner_precision(refiner) != precision) {
        /* f16 asked for and not runnable here: f32 runs, and the CLI's warning says why. */
        fprintf(stderr, "warning: --precision f16 runs as f32 here: %s\n",
                dgor_refiner_precision_fallback(refiner));
    }
    fprintf(stderr, "dgor-gpu %s on %s\n", dgor_version(), dgor_refiner_adapter(refiner));

    status = dgor_refine(refiner, width, height, rgb, disparity, depth, depth_kind, outputs[0],
                         outputs[1], outputs[2]);
    if (status != DGOR_OK) {
        fprintf(stderr, "error: %s\n", dgor_last_error());
        goto done;
    }
    for (i = 0; i < noutputs; i++) {
        if (!write_floats(positional[5 + i], outputs[i], pixels)) {
            status = EXIT_INPUT;
            goto done;
        }
    }
    fprintf(stderr, "refined %ux%u\n", (unsigned)width, (unsigned)height);

done:
    dgor_refiner_free(refiner);
    for (i = 0; i < 3; i++) {
        free(outputs[i]);
    }
    free(depth);
    free(disparity);
    free(rgb);
    return status;
}
