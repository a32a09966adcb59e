/*
 * bench_export: time st_query_mu in a C loop (benchmarks/bench_export.py runs it).
 *
 *   bench_export TABLE.bin STATES.bin REPEATS [PLANS.bin]
 *
 * STATES.bin holds rows of (state..., t_elapsed, v_d, stance, mu) as doubles (mu
 * NaN: no friction cone, st_query's answer).
 * Prints the time st_open took, the mean ns per query over REPEATS passes of a plain loop,
 * then the median, 99th and 99.9th percentiles and the largest single query of one timed
 * pass (each timed alone: those include the clock's own cost, printed too),
 * and the 99.9th percentile and the largest of each query's own cost: the
 * best of it and RETRIES more runs of it right after (what the OS takes
 * lands in one run, not in all five).
 * With PLANS.bin, the plans of the timed pass as rows of (T_s0, T_s1, p_x,
 * p_y, source, reason) doubles, for scoring them.
 */
#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "steptiming.h"

#define RETRIES 4

static double now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec * 1e9 + (double)ts.tv_nsec;
}

static int cmp(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

int main(int argc, char **argv)
{
    st_table *t;
    FILE *f, *fo = NULL;
    long size, n, i, r, repeats, w;
    int dims;
    double *rows, *lap, *own, t0, total, sink = 0.0, clock_ns, open_ms;
    st_plan p;
    if (argc != 4 && argc != 5) {
        fprintf(stderr, "usage: bench_export TABLE.bin STATES.bin REPEATS [PLANS.bin]\n");
        return 2;
    }
    t0 = now_ns();
    t = st_open(argv[1]);
    open_ms = (now_ns() - t0) / 1e6;
    if (!t) {
        fprintf(stderr, "%s\n", st_error());
        return 1;
    }
    dims = st_state_dims(t);
    w = dims + 4;
    f = fopen(argv[2], "rb");
    if (!f || fseek(f, 0, SEEK_END) != 0 || (size = ftell(f)) < 0 || fseek(f, 0, SEEK_SET))
        return 1;
    n = size / (long)(sizeof(double) * (size_t)w);
    rows = malloc((size_t)size);
    lap = malloc(sizeof(double) * (size_t)n);
    own = malloc(sizeof(double) * (size_t)n);
    if (!rows || !lap || !own || fread(rows, sizeof(double), (size_t)(n * w), f) != (size_t)(n * w))
        return 1;
    fclose(f);
    repeats = atol(argv[3]);
    if (argc == 5 && !(fo = fopen(argv[4], "wb")))
        return 1;
    for (i = 0; i < n; i++) { /* warm the caches once */
        const double *s = rows + i * w;
        st_query_mu(t, s, s[dims], s[dims + 1], NAN, s[dims + 3], (int)s[dims + 2], &p);
        sink += p.T_s0;
    }
    t0 = now_ns();
    for (r = 0; r < repeats; r++)
        for (i = 0; i < n; i++) {
            const double *s = rows + i * w;
            st_query_mu(t, s, s[dims], s[dims + 1], NAN, s[dims + 3], (int)s[dims + 2], &p);
            sink += p.T_s0;
        }
    total = now_ns() - t0;
    t0 = now_ns();
    for (i = 0; i < 1000; i++)
        sink += now_ns() * 0.0;
    clock_ns = (now_ns() - t0) / 1000.0;
    for (i = 0; i < n; i++) {
        const double *s = rows + i * w;
        double a = now_ns(), b;
        int k;
        st_query_mu(t, s, s[dims], s[dims + 1], NAN, s[dims + 3], (int)s[dims + 2], &p);
        lap[i] = now_ns() - a;
        sink += p.T_s0;
        /* the query's own cost: the best of RETRIES more (a preemption of
         * the process lands in one of them, not in all) */
        own[i] = lap[i];
        for (k = 0; k < RETRIES; k++) {
            st_plan q;
            a = now_ns();
            st_query_mu(t, s, s[dims], s[dims + 1], NAN, s[dims + 3], (int)s[dims + 2], &q);
            b = now_ns() - a;
            sink += q.T_s0;
            if (b < own[i])
                own[i] = b;
        }
        if (fo) {
            double rec[6];
            rec[0] = p.T_s0;
            rec[1] = p.T_s1;
            rec[2] = p.p_x;
            rec[3] = p.p_y;
            rec[4] = p.source;
            rec[5] = p.reason;
            if (fwrite(rec, sizeof(double), 6, fo) != 6)
                return 1;
        }
    }
    if (fo)
        fclose(fo);
    qsort(lap, (size_t)n, sizeof(double), cmp);
    qsort(own, (size_t)n, sizeof(double), cmp);
    printf("open_ms %.1f ", open_ms);
    printf("mean_ns %.2f median_ns %.1f p99_ns %.1f p999_ns %.1f max_ns %.1f clock_ns %.1f n %ld "
           "sink %g\n", total / (double)(repeats * n), lap[n / 2], lap[(long)(0.99 * (double)n)],
           lap[(long)(0.999 * (double)n)], lap[n - 1], clock_ns, n, sink);
    printf("own_p999_ns %.1f own_max_ns %.1f\n", own[(long)(0.999 * (double)n)], own[n - 1]);
    st_close(t);
    free(rows);
    free(lap);
    free(own);
    return 0;
}
