/* A sound device for tests: a stand-in for libasound.so.2 that plays in
 * real time. ALSA's own `null` and `file` plugins take sound as fast as it
 * comes, so they cannot run dry; this one drains its buffer at the rate
 * asked, as a sound card does, and so reports underruns like one: when the
 * program falls behind, the next write fails with -EPIPE until it recovers.
 * Only the calls raytro-pcm makes (pcm/src/lib.rs) exist.
 *
 *   RAYTRO_FAKE_ALSA_OUT    file that receives every frame written (raw)
 *   RAYTRO_FAKE_ALSA_STALL  after this many frames, one write sleeps 0.4 s:
 *                           the writer is late, the buffer runs dry
 *
 * Built by tests/sound.rs with `cc -shared -fPIC`. */
#include <errno.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include <unistd.h>

typedef struct {
    FILE *out;
    unsigned rate;
    long buffer;        /* frames the device holds */
    long queued;        /* frames written since the device (re)started */
    double started;     /* when the first of them began to play; < 0 before */
    long total;         /* frames written in all */
    long stall_at;      /* frames after which one write stalls; < 0 never */
    int xrun;           /* ran dry: writes fail until recovered */
} pcm;

static double now(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return t.tv_sec + t.tv_nsec * 1e-9;
}

/* Frames played of those queued since the start. */
static long played(pcm *p) {
    if (p->started < 0) return 0;
    long n = (long)((now() - p->started) * p->rate);
    return n;
}

static void check_dry(pcm *p) {
    if (p->started >= 0 && played(p) > p->queued) p->xrun = 1;
}

int snd_lib_error_set_handler(void *handler) { (void)handler; return 0; }

int snd_pcm_open(void **handle, const char *name, int stream, int mode) {
    (void)name; (void)stream; (void)mode;
    pcm *p = calloc(1, sizeof *p);
    const char *out = getenv("RAYTRO_FAKE_ALSA_OUT");
    const char *stall = getenv("RAYTRO_FAKE_ALSA_STALL");
    p->out = out ? fopen(out, "wb") : NULL;
    p->started = -1;
    p->stall_at = stall ? atol(stall) : -1;
    *handle = p;
    return 0;
}

int snd_pcm_set_params(void *h, int format, int access, unsigned channels, unsigned rate, int resample, unsigned latency_us) {
    (void)format; (void)access; (void)resample;
    pcm *p = h;
    if (channels != 2 || rate == 0) return -EINVAL;
    p->rate = rate;
    p->buffer = (long)((double)rate * latency_us / 1e6);
    if (p->buffer < 64) p->buffer = 64;
    return 0;
}

long snd_pcm_writei(void *h, const void *frames, unsigned long n) {
    pcm *p = h;
    check_dry(p);
    if (p->xrun) return -EPIPE;
    if (p->stall_at >= 0 && p->total >= p->stall_at) {
        p->stall_at = -1;
        usleep(400000);
        check_dry(p);
        if (p->xrun) return -EPIPE;
    }
    long space;
    /* Blocking mode: wait for room, as a full buffer makes a card wait. */
    while ((space = p->buffer - (p->queued - played(p))) <= 0) usleep(1000);
    long k = (long)n < space ? (long)n : space;
    if (p->out) fwrite(frames, 4, (size_t)k, p->out);
    if (p->started < 0) p->started = now();
    p->queued += k;
    p->total += k;
    return k;
}

int snd_pcm_delay(void *h, long *delay) {
    pcm *p = h;
    check_dry(p);
    if (p->xrun) return -EPIPE;
    long d = p->queued - played(p);
    *delay = d > 0 ? d : 0;
    return 0;
}

int snd_pcm_recover(void *h, int err, int silent) {
    (void)silent;
    pcm *p = h;
    if (err != -EPIPE) return err;
    /* Prepared again: it starts anew with the next write. */
    p->xrun = 0;
    p->queued = 0;
    p->started = -1;
    return 0;
}

int snd_pcm_drain(void *h) {
    pcm *p = h;
    while (p->started >= 0 && played(p) < p->queued) usleep(1000);
    return 0;
}

int snd_pcm_close(void *h) {
    pcm *p = h;
    if (p->out) fclose(p->out);
    free(p);
    return 0;
}

const char *snd_strerror(int err) { (void)err; return "fake device error"; }
