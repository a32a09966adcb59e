/*
 * steptiming.c: the step-timing policy of a lutgen table (see steptiming.h).
 *
 * A port of lutserve's Policy(live="sequential") and of lutgen's sequential
 * solvers: the same cell, the same reason order, the same floating-point
 * operations in the same order, so that an answer equals Policy's to the
 * last bit when both use the same libm and neither contracts a * b + c into
 * a fused multiply-add (compile with -ffp-contract=off where the target has
 * FMA; the difference is otherwise a few ulps).
 *
 * C99 and libm. No allocation after st_open, no global but the thread-local
 * error string.
 */
#include "steptiming.h"

#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#if defined(__STDC_VERSION__) && __STDC_VERSION__ >= 201112L && !defined(__STDC_NO_THREADS__)
#define ST_TLS _Thread_local
#elif defined(__GNUC__) || defined(__clang__)
#define ST_TLS __thread
#elif defined(_MSC_VER)
#define ST_TLS __declspec(thread)
#else
#error "steptiming.c needs thread-local storage for st_error"
#endif

static ST_TLS char st_err[256];

static void fail(const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(st_err, sizeof st_err, fmt, ap);
    va_end(ap);
}

const char *st_error(void) { return st_err; }

/* --- constants ----------------------------------------------------------- */

/* BEGIN written by lutgen export from lutgen's definitions: do not edit */
/* the packed parameters (lutgen.LipParams.as_array, LipParams3D) */
enum { TC, XD, VD, TMIN, TMAX, LMAX, W1X, W1V, W2X, W2V, QX, QV, TSD, PLO, CONE, YR,
       VYR, LYMIN, LYMAX, W1YX, W1YV, W2YX, W2YV, QYX, QYV, YL, VYL, WD, VY,
       N_PARAMS_3D };
#define N_PARAMS_2D 15
#define HEADER_SIZE 200
/* sequential solve: T_s1 grid points, candidate minima refined, tolerance [s] */
#define N_SEQ_GRID 57
#define N_REFINE 3
#define XTOL 1e-11
/* why a plan was solved live, in the order of precedence */
enum { OK, OUT_OF_DOMAIN, CRITICAL_LINE, FOOTHOLD_BOUND, FLAGGED_CELL, ELAPSED_BOUND, FRICTION_CONE, PUSH };
#define BIT_CRITICAL_LINE 1u
#define BIT_FOOTHOLD_BOUND 2u
#define BIT_CONE_EDGE 8u
/* the friction cone: its edges' bracket (relative), an excess read as 0 [m],
 * the excess a table with a cone answers within [m] */
#define CONE_FUZZ 9.094947017729282e-13
#define CONE_ROUNDING 1e-12
#define CONE_ABS 0.001
/* END written by lutgen export */
#define MAX_AXES 8 /* the state's 4, t_elapsed, v_d, v_y, mu */
#define HEADER_AXES 6 /* the header's axis sizes; v_y's and mu's have slots of their own */
/* Largest deviation of a coordinate from its uniform position, in steps,
 * for which the cell guess (then one correction) is exact (lutserve._interp). */
#define UNIFORM_TOL 1e-6

/* --- the table ---------------------------------------------------------- */

typedef struct {
    int ndim;
    size_t n[MAX_AXES];
    const double *ax[MAX_AXES];
    double step[MAX_AXES];
    double inv_step[MAX_AXES]; /* 1 / step: the cell guess by a multiplication */
    size_t ps[MAX_AXES]; /* point strides */
    size_t cs[MAX_AXES]; /* cell strides */
    size_t corner[1 << MAX_AXES]; /* offset of corner c (bit d: + ps[d]) */
    const double *values; /* nfields per point */
    const unsigned char *flags;
    double tol; /* elapsed_tol */
} st_grid;

struct st_table {
    unsigned char *buf;
    int state_dims, nfields, has_t, has_v, has_vy, has_mu, has_face, naxes, has_td;
    double prm[N_PARAMS_3D];
    double z_c; /* [m]: a query's mu is a cone of radius mu z_c */
    /* the table's own friction (inf: no cone of its own), the mu of a query
     * that gives none; the cone of a table's plans, on its mu axis or not */
    double mu;
    st_grid grid, face;
    /* with a touchdown table: it (3 fields over the end-of-step velocities)
     * and the cells' elapsed_from (lutgen._touchdown) */
    st_grid td;
    const double *elapsed_from;
    char hash[65];
    /* the sequential stage 2's T_s1 grid and cosh, sinh of T_s1 / T_c there:
     * they depend on T_c, T_min, T_max alone (not on v_d) */
    double seq_grid[6][N_SEQ_GRID];
};

int st_state_dims(const st_table *t) { return t ? t->state_dims : 0; }

const char *st_table_hash(const st_table *t) { return t ? t->hash : ""; }

void st_close(st_table *t)
{
    if (t) {
        free(t->buf);
        free(t);
    }
}

/* --- reading and validating table.bin ------------------------------------ */

static uint32_t rd32(const unsigned char *p)
{
    return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}

static uint64_t rd64(const unsigned char *p) { return (uint64_t)rd32(p) | (uint64_t)rd32(p + 4) << 32; }

static double rdf64(const unsigned char *p)
{
    uint64_t u = rd64(p);
    double d;
    memcpy(&d, &u, sizeof d);
    return d;
}

/* CRC-32 (ISO-HDLC, as zlib's crc32), table built on the stack */
static uint32_t crc32_of(const unsigned char *p, size_t n)
{
    uint32_t table[256], c = 0xFFFFFFFFu;
    size_t i;
    int k;
    for (i = 0; i < 256; i++) {
        uint32_t r = (uint32_t)i;
        for (k = 0; k < 8; k++)
            r = (r & 1u) ? 0xEDB88320u ^ (r >> 1) : r >> 1;
        table[i] = r;
    }
    for (i = 0; i < n; i++)
        c = table[(c ^ p[i]) & 0xFFu] ^ (c >> 8);
    return c ^ 0xFFFFFFFFu;
}

static int host_is_little_endian(void)
{
    const uint16_t one = 1;
    unsigned char b;
    memcpy(&b, &one, 1);
    return b == 1;
}

/* a += b * c in size_t, 0 on overflow */
static int add_mul(size_t *a, size_t b, size_t c)
{
    if (c != 0 && b > (SIZE_MAX - *a) / c)
        return 0;
    *a += b * c;
    return 1;
}

static size_t pad8(size_t n) { return (n + 7u) & ~(size_t)7u; }

/* the sections of one grid: coordinates are shared, values and flags own */
static int grid_bytes(const size_t *n, int ndim, int nf, size_t *vbytes, size_t *fbytes)
{
    size_t pts = 1, cells = 1;
    int d;
    for (d = 0; d < ndim; d++) {
        if (pts > SIZE_MAX / n[d])
            return 0;
        pts *= n[d];
        cells *= n[d] - 1;
    }
    *vbytes = 0;
    if (!add_mul(vbytes, pts, (size_t)nf * 8u))
        return 0;
    *fbytes = pad8(cells);
    return *fbytes >= cells;
}

static void grid_strides(st_grid *g)
{
    int d, c;
    size_t p = 1, cc = 1;
    for (d = g->ndim - 1; d >= 0; d--) {
        g->ps[d] = p;
        g->cs[d] = cc;
        p *= g->n[d];
        cc *= g->n[d] - 1;
    }
    for (c = 0; c < 1 << g->ndim; c++) {
        g->corner[c] = 0;
        for (d = 0; d < g->ndim; d++)
            if ((c >> d) & 1)
                g->corner[c] += g->ps[d];
    }
}

static int check_axis(const double *a, size_t n, int d, double *step)
{
    size_t i;
    double dev = 0.0;
    for (i = 0; i < n; i++) {
        if (!isfinite(a[i])) {
            fail("table.bin: axis %d has a non-finite coordinate", d);
            return 0;
        }
        if (i > 0 && !(a[i] > a[i - 1])) {
            fail("table.bin: axis %d is not increasing", d);
            return 0;
        }
    }
    *step = (a[n - 1] - a[0]) / (double)(n - 1);
    for (i = 0; i < n; i++) {
        double e = fabs(a[i] - (a[0] + *step * (double)i)) / *step;
        if (e > dev)
            dev = e;
    }
    if (!(dev <= UNIFORM_TOL)) {
        fail("table.bin: axis %d is not uniformly spaced", d);
        return 0;
    }
    return 1;
}

static int all_finite(const double *v, size_t n)
{
    size_t i;
    for (i = 0; i < n; i++)
        if (!isfinite(v[i]))
            return 0;
    return 1;
}

/* A grid's ndim axes of sizes n at b + *off, which moves past them:
 * checked, with their steps and strides (the full grid's and the touchdown
 * table's alike; the face shares the full grid's). */
static int place_axes(st_grid *g, int ndim, const size_t *n, const unsigned char *b,
                      size_t *off)
{
    int d;
    g->ndim = ndim;
    for (d = 0; d < ndim; d++) {
        g->n[d] = n[d];
        g->ax[d] = (const double *)(const void *)(b + *off);
        *off += 8 * n[d];
        if (!check_axis(g->ax[d], n[d], d, &g->step[d]))
            return 0;
        g->inv_step[d] = 1.0 / g->step[d];
    }
    grid_strides(g);
    return 1;
}

/* A grid's values (vbytes, all finite) then its cell flags (fbytes) at
 * b + *off, which moves past both: the full grid's and the face's alike. */
static int place_values(st_grid *g, const unsigned char *b, size_t *off, size_t vbytes,
                        size_t fbytes)
{
    g->values = (const double *)(const void *)(b + *off);
    *off += vbytes;
    if (!all_finite(g->values, vbytes / 8)) {
        fail("table.bin: the table has non-finite values");
        return 0;
    }
    g->flags = b + *off;
    *off += fbytes;
    return 1;
}

static unsigned char *read_file(const char *path, size_t *size)
{
    FILE *f = fopen(path, "rb");
    unsigned char *buf;
    long end;
    if (!f) {
        fail("cannot open %s", path);
        return NULL;
    }
    if (fseek(f, 0, SEEK_END) != 0 || (end = ftell(f)) < 0 || fseek(f, 0, SEEK_SET) != 0) {
        fail("cannot read %s (not a regular file?)", path);
        fclose(f);
        return NULL;
    }
    *size = (size_t)end;
    buf = (unsigned char *)malloc(*size ? *size : 1);
    if (!buf) {
        fail("out of memory reading %s (%lu bytes)", path, (unsigned long)*size);
        fclose(f);
        return NULL;
    }
    if (fread(buf, 1, *size, f) != *size) {
        fail("cannot read %s", path);
        free(buf);
        fclose(f);
        return NULL;
    }
    fclose(f);
    return buf;
}

/* the whole file read, its structure checked; 0 and st_err set otherwise */
static int parse(st_table *t, const unsigned char *b, size_t size)
{
    static const unsigned char magic[8] = {0x89, 'S', 'T', 'L', '\r', '\n', 0x1a, '\n'};
    size_t n[MAX_AXES], off, need, vbytes, fbytes, fvbytes = 0, ffbytes = 0, coords = 0;
    size_t tn[2] = {0, 0}, tvbytes = 0, tfbytes = 0, cells = 1;
    uint32_t version, nparams;
    int d, k;
    if (size < HEADER_SIZE) {
        fail("table.bin: truncated (%lu bytes, the header alone is %d)", (unsigned long)size,
             HEADER_SIZE);
        return 0;
    }
    if (memcmp(b, magic, 8) != 0) {
        fail("table.bin: not a steptiming table (bad magic number)");
        return 0;
    }
    version = rd32(b + 8);
    if (version != ST_FORMAT_VERSION) {
        fail("table.bin: format version %lu, this library reads %d; export the table again "
             "with the matching lutgen", (unsigned long)version, ST_FORMAT_VERSION);
        return 0;
    }
    if (rd64(b + 16) != (uint64_t)size) {
        fail("table.bin: %lu bytes, the header says %llu (truncated or extended)",
             (unsigned long)size, (unsigned long long)rd64(b + 16));
        return 0;
    }
    if (crc32_of(b + 16, size - 16) != rd32(b + 12)) {
        fail("table.bin: checksum mismatch (the file is damaged)");
        return 0;
    }
    t->state_dims = (int)rd32(b + 24);
    t->has_t = (int)rd32(b + 28);
    t->has_v = (int)rd32(b + 32);
    t->has_face = (int)rd32(b + 36);
    t->nfields = (int)rd32(b + 40);
    nparams = rd32(b + 44);
    if (!((t->state_dims == 2 && t->nfields == 3 && nparams == N_PARAMS_2D)
          || (t->state_dims == 4 && t->nfields == 4 && nparams == N_PARAMS_3D))) {
        fail("table.bin: inconsistent kind (state dims %d, %d fields, %lu parameters)",
             t->state_dims, t->nfields, (unsigned long)nparams);
        return 0;
    }
    if ((t->has_t | t->has_v | t->has_face) & ~1 || (t->has_face && !t->has_t)) {
        fail("table.bin: bad axis flags");
        return 0;
    }
    t->has_vy = rd32(b + 172) != 0; /* v_y's axis size, 0: none */
    if (t->has_vy && t->state_dims != 4) {
        fail("table.bin: a v_y axis on a 2-D table");
        return 0;
    }
    t->has_mu = rd64(b + 192) != 0; /* mu's axis size, 0: none */
    t->naxes = t->state_dims + t->has_t + t->has_v + t->has_vy + t->has_mu;
    for (d = 0; d < HEADER_AXES; d++) {
        uint64_t nd = rd64(b + 48 + 8 * d);
        if (d < t->naxes - t->has_vy - t->has_mu ? (nd < 2 || nd > (1u << 24)) : nd != 0) {
            fail("table.bin: bad size of axis %d", d);
            return 0;
        }
        n[d] = (size_t)nd;
        coords += n[d];
    }
    if (t->has_vy) {
        uint32_t nd = rd32(b + 172);
        if (nd < 2 || nd > (1u << 24)) {
            fail("table.bin: bad size of the v_y axis");
            return 0;
        }
        n[t->naxes - 1 - t->has_mu] = (size_t)nd;
        coords += nd;
    }
    if (t->has_mu) {
        uint64_t nd = rd64(b + 192);
        if (nd < 2 || nd > (1u << 24)) {
            fail("table.bin: bad size of the mu axis");
            return 0;
        }
        n[t->naxes - 1] = (size_t)nd;
        coords += (size_t)nd;
    }
    t->grid.tol = rdf64(b + 96);
    if (!(t->grid.tol >= 0.0 && t->grid.tol < 1e-3)) {
        fail("table.bin: bad elapsed tolerance");
        return 0;
    }
    memcpy(t->hash, b + 104, 64);
    t->hash[64] = '\0';
    t->has_td = (int)rd32(b + 168);
    if (t->has_td & ~1 || (t->has_td && t->naxes != 4)
        || (t->has_td && t->state_dims != 4)) {
        fail("table.bin: bad touchdown flags");
        return 0;
    }
    for (d = 0; d < 2; d++) {
        uint64_t nd = rd64(b + 176 + 8 * d);
        if (t->has_td ? (nd < 2 || nd > (1u << 24)) : nd != 0) {
            fail("table.bin: bad size of touchdown axis %d", d);
            return 0;
        }
        tn[d] = (size_t)nd;
    }
    for (k = 0; k < 64; k++)
        if (!((t->hash[k] >= '0' && t->hash[k] <= '9') || (t->hash[k] >= 'a' && t->hash[k] <= 'f')
              || t->hash[k] == '\0')) {
            fail("table.bin: bad table hash");
            return 0;
        }
    /* section sizes, overflow-checked, against the file's */
    if (!grid_bytes(n, t->naxes, t->nfields, &vbytes, &fbytes)) {
        fail("table.bin: sizes overflow");
        return 0;
    }
    need = HEADER_SIZE;
    if (!add_mul(&need, nparams + 2 + coords, 8) || !add_mul(&need, vbytes, 1)
        || !add_mul(&need, fbytes, 1)) {
        fail("table.bin: sizes overflow");
        return 0;
    }
    if (t->has_face) {
        size_t fn[MAX_AXES];
        int e = 0;
        for (d = 0; d < t->naxes; d++)
            if (d != t->state_dims)
                fn[e++] = n[d];
        if (!grid_bytes(fn, t->naxes - 1, t->nfields, &fvbytes, &ffbytes)
            || !add_mul(&need, fvbytes, 1) || !add_mul(&need, ffbytes, 1)) {
            fail("table.bin: sizes overflow");
            return 0;
        }
    }
    if (t->has_td) {
        for (d = 0; d < t->naxes; d++)
            cells *= n[d] - 1; /* <= the points, which did not overflow */
        if (!grid_bytes(tn, 2, 3, &tvbytes, &tfbytes) || !add_mul(&need, cells, 8)
            || !add_mul(&need, tn[0] + tn[1], 8) || !add_mul(&need, tvbytes, 1)
            || !add_mul(&need, tfbytes, 1)) {
            fail("table.bin: sizes overflow");
            return 0;
        }
    }
    if (need != size) {
        fail("table.bin: %lu bytes, its sections need %lu", (unsigned long)size,
             (unsigned long)need);
        return 0;
    }
    /* sections; every offset is a multiple of 8 (malloc aligns the buffer) */
    off = HEADER_SIZE;
    for (k = 0; k < (int)nparams; k++)
        t->prm[k] = rdf64(b + off + 8 * (size_t)k);
    off += 8 * (size_t)nparams;
    t->z_c = rdf64(b + off);
    t->mu = rdf64(b + off + 8);
    off += 16;
    if (!(isfinite(t->z_c) && t->z_c > 0.0)) {
        fail("table.bin: bad CoM height z_c");
        return 0;
    }
    /* CONE is the friction cone's radius mu z_c (LipParams.cone_radius),
     * inf without a cone; a table with a mu axis has a mu of its own */
    if (!(t->mu > 0.0) || !(t->prm[CONE] == (isinf(t->mu) ? HUGE_VAL : t->mu * t->z_c))
        || (t->has_mu && isinf(t->mu))) {
        fail("table.bin: bad friction mu or cone radius");
        return 0;
    }
    if (!all_finite(t->prm, CONE) || !all_finite(t->prm + CONE + 1, nparams - CONE - 1)
        || !(t->prm[TC] > 0.0) || !(t->prm[TMIN] >= 0.0)
        || !(t->prm[TMAX] >= t->prm[TMIN]) || !(t->prm[PLO] < t->prm[LMAX])
        || (nparams == N_PARAMS_3D && !(t->prm[LYMIN] < t->prm[LYMAX]))) {
        fail("table.bin: bad parameters");
        return 0;
    }
    if (!place_axes(&t->grid, t->naxes, n, b, &off))
        return 0;
    if (t->has_mu) {
        /* frictions > 0, the table's own on the axis: a query without a mu
         * reads it */
        const double *a = t->grid.ax[t->naxes - 1];
        if (!(a[0] > 0.0 && a[0] <= t->mu && t->mu <= a[n[t->naxes - 1] - 1])) {
            fail("table.bin: the mu axis must be > 0 and hold the table's own mu");
            return 0;
        }
    }
    if (!place_values(&t->grid, b, &off, vbytes, fbytes))
        return 0;
    if (t->has_face) {
        int e = 0;
        double tmax = t->grid.ax[t->state_dims][n[t->state_dims] - 1];
        if (tmax != t->prm[TMIN]) {
            fail("table.bin: a face table needs the t_elapsed axis to end at T_min");
            return 0;
        }
        t->face.ndim = t->naxes - 1;
        for (d = 0; d < t->naxes; d++) {
            if (d == t->state_dims)
                continue;
            t->face.n[e] = n[d];
            t->face.ax[e] = t->grid.ax[d];
            t->face.step[e] = t->grid.step[d];
            t->face.inv_step[e] = t->grid.inv_step[d];
            e++;
        }
        grid_strides(&t->face);
        if (!place_values(&t->face, b, &off, fvbytes, ffbytes))
            return 0;
        t->face.tol = 0.0;
    }
    if (t->has_td) {
        size_t i;
        t->elapsed_from = (const double *)(const void *)(b + off);
        off += 8 * cells;
        for (i = 0; i < cells; i++)
            if (!(t->elapsed_from[i] >= 0.0)) { /* +inf (none) passes, NaN does not */
                fail("table.bin: bad elapsed_from");
                return 0;
            }
        if (!place_axes(&t->td, 2, tn, b, &off)
            || !place_values(&t->td, b, &off, tvbytes, tfbytes))
            return 0;
        t->td.tol = 0.0;
    }
    return 1;
}

static void stage2_grid(const double *prm, double g[6][N_SEQ_GRID]);

st_table *st_open(const char *path)
{
    st_table *t;
    size_t size = 0;
    st_err[0] = '\0';
    if (!path) {
        fail("st_open: path is NULL");
        return NULL;
    }
    if (!host_is_little_endian()) {
        fail("st_open: table.bin is little-endian and this host is not");
        return NULL;
    }
    t = (st_table *)calloc(1, sizeof *t);
    if (!t) {
        fail("st_open: out of memory");
        return NULL;
    }
    t->buf = read_file(path, &size);
    if (!t->buf || !parse(t, t->buf, size)) {
        char why[sizeof st_err];
        memcpy(why, st_err, sizeof why);
        snprintf(st_err, sizeof st_err, "%.100s: %.150s", path, why);
        st_close(t);
        return NULL;
    }
    stage2_grid(t->prm, t->seq_grid);
    return t;
}

/* --- interpolation (lutserve._interp) ------------------------------------- */

/* the cell along one axis, or -1 outside; *frac the position in it */
static inline long axis_cell(const st_grid *g, int d, double q, double *frac)
{
    const double *a = g->ax[d];
    long nd = (long)g->n[d], i;
    double lo, g_;
    if (!(a[0] <= q && q <= a[nd - 1]))
        return -1;
    /* q >= a[0], so the quotients are >= 0 and truncation is floor. The
     * guess by a multiplication (a division costs more than the rest of the
     * search); within 1e-3 of a node by the division of lutserve._interp, so
     * that a query on a node (which both neighbours contain) gets the cell
     * Python picks: elsewhere any guess one off ends in the same cell. */
    g_ = (q - a[0]) * g->inv_step[d];
    i = (long)g_;
    if (g_ - (double)i < 1e-3 || g_ - (double)i > 1.0 - 1e-3)
        i = (long)((q - a[0]) / g->step[d]);
    if (i > nd - 2)
        i = nd - 2;
    if (i < 0)
        i = 0;
    if (q < a[i] && i > 0)
        i -= 1;
    else if (q > a[i + 1] && i < nd - 2)
        i += 1;
    lo = a[i];
    *frac = (q - lo) / (a[i + 1] - lo);
    return i;
}

static int cell_code(unsigned f)
{
    if (f & BIT_CRITICAL_LINE)
        return CRITICAL_LINE;
    if (f & BIT_FOOTHOLD_BOUND)
        return FOOTHOLD_BOUND;
    if (f == BIT_CONE_EDGE) /* the cone's edge alone; with the regret bit, flagged_cell */
        return FRICTION_CONE;
    return f != 0 ? FLAGGED_CELL : OK;
}

/* The elapsed-time bound on an interpolated T_s0 (*r0): the code, and *r0
 * set to the bound when it is below it by rounding only */
static int elapsed_bound(const st_grid *g, int code, double lo0, double *r0)
{
    if (code == OK && lo0 >= 0.0 && *r0 < lo0) {
        if (*r0 >= lo0 - g->tol)
            *r0 = lo0; /* rounding of an interpolated bound */
        else
            return ELAPSED_BOUND;
    }
    return code;
}

/* --- interpolation of 3-D tables (lutserve._interp._interp4) -------------- */

/* One axis of a 3-D table on its four state axes: the cell (-1 outside)
 * and the position t in it. The guess by a multiplication, then one
 * correction against the stored coordinates, which decide (a query on a
 * node, in both neighbours, gets the cell of the guess); t by the same
 * multiplication: the divisions were a tenth of the answer's time. */
static inline long cell4(const st_grid *g, int d, double q, double *t)
{
    const double *a = g->ax[d];
    long last = (long)g->n[d] - 2, i;
    double inv = g->inv_step[d];
    if (!(a[0] <= q && q <= a[last + 1]))
        return -1;
    i = (long)((q - a[0]) * inv); /* >= 0: truncation is the floor */
    if (i > last)
        i = last;
    if (q < a[i])
        i -= 1;
    else if (q > a[i + 1])
        i += 1;
    *t = (q - a[i]) * inv;
    return i;
}

/* Two lanes of doubles: the vector registers of GCC and Clang (SSE2, NEON),
 * else a struct of two; lane k of each operation is the scalar operation on
 * lane k, so both give the same bits (tests build both). */
#if (defined(__GNUC__) || defined(__clang__)) && !defined(ST_PORTABLE)
typedef double st_v2 __attribute__((vector_size(16)));
#define V2_SPLAT(a) ((st_v2){(a), (a)})
#define V2_LOAD(v, p) memcpy(&(v), (p), 16)
#define V2_MUL(a, b) ((a) * (b))
#define V2_ADD(a, b) ((a) + (b))
#define V2_LANE(v, k) ((v)[k])
#else
typedef struct { double l[2]; } st_v2;
static st_v2 v2_splat(double a) { st_v2 v; v.l[0] = v.l[1] = a; return v; }
static st_v2 v2_mul(st_v2 a, st_v2 b) { a.l[0] *= b.l[0]; a.l[1] *= b.l[1]; return a; }
static st_v2 v2_add(st_v2 a, st_v2 b) { a.l[0] += b.l[0]; a.l[1] += b.l[1]; return a; }
#define V2_SPLAT(a) v2_splat(a)
#define V2_LOAD(v, p) memcpy((v).l, (p), 16)
#define V2_MUL(a, b) v2_mul((a), (b))
#define V2_ADD(a, b) v2_add((a), (b))
#define V2_LANE(v, k) ((v).l[k])
#endif

/* interp for a 3-D table on its four state axes (4 fields): the corner
 * weights of interp, and the 16 weighted corners summed pairwise, (c, c + 8)
 * for c = 0..7 then ((0 + 1) + (2 + 3)) + ((4 + 5) + (6 + 7)), as
 * lutserve._interp._sums4 does: four additions deep instead of 16 (the sum
 * in index order was a quarter of the answer's time). */
static int interp4(const st_grid *g, const double *q, double lo0, double *r)
{
    double t0 = 0.0, t1 = 0.0, t2 = 0.0, t3 = 0.0, u0, u1, u2, w2[4], w3[8];
    long i0 = cell4(g, 0, q[0], &t0), i1 = cell4(g, 1, q[1], &t1);
    long i2 = cell4(g, 2, q[2], &t2), i3 = cell4(g, 3, q[3], &t3);
    const double *v0;
    const size_t *o = g->corner;
    st_v2 U3, T3, xa, ya, xb, yb, xc, yc, xd, yd;
    int code;
    if ((i0 | i1 | i2 | i3) < 0) {
        r[0] = r[1] = r[2] = r[3] = NAN;
        return OUT_OF_DOMAIN;
    }
    v0 = g->values + ((size_t)i0 * g->ps[0] + (size_t)i1 * g->ps[1] + (size_t)i2 * g->ps[2]
                      + (size_t)i3) * 4u;
    code = cell_code(g->flags[(size_t)i0 * g->cs[0] + (size_t)i1 * g->cs[1]
                              + (size_t)i2 * g->cs[2] + (size_t)i3]);
    u0 = 1.0 - t0;
    u1 = 1.0 - t1;
    u2 = 1.0 - t2;
    U3 = V2_SPLAT(1.0 - t3);
    T3 = V2_SPLAT(t3);
    w2[0] = u0 * u1;
    w2[1] = t0 * u1;
    w2[2] = u0 * t1;
    w2[3] = t0 * t1;
    w3[0] = w2[0] * u2;
    w3[1] = w2[1] * u2;
    w3[2] = w2[2] * u2;
    w3[3] = w2[3] * u2;
    w3[4] = w2[0] * t2;
    w3[5] = w2[1] * t2;
    w3[6] = w2[2] * t2;
    w3[7] = w2[3] * t2;
    /* corners c and c + 8 differ in the last axis, adjacent points: their
     * fields 0, 1 weighted and added into X, fields 2, 3 into Y. Written out
     * as a macro: a function or a loop over arrays here costs a tenth of
     * the answer in GCC -O2 (values kept in memory). */
#define ST_PAIR(c, X, Y)                                                                 \
    do {                                                                                 \
        const double *p_ = v0 + o[c] * 4u;                                               \
        st_v2 w_ = V2_SPLAT(w3[c]), wl_ = V2_MUL(w_, U3), wh_ = V2_MUL(w_, T3), x0_, y0_, \
              x1_, y1_;                                                                  \
        V2_LOAD(x0_, p_);                                                                \
        V2_LOAD(y0_, p_ + 2);                                                            \
        V2_LOAD(x1_, p_ + 4);                                                            \
        V2_LOAD(y1_, p_ + 6);                                                            \
        X = V2_ADD(V2_MUL(wl_, x0_), V2_MUL(wh_, x1_));                                  \
        Y = V2_ADD(V2_MUL(wl_, y0_), V2_MUL(wh_, y1_));                                  \
    } while (0)
    ST_PAIR(0, xa, ya);
    ST_PAIR(1, xb, yb);
    xa = V2_ADD(xa, xb);
    ya = V2_ADD(ya, yb);
    ST_PAIR(2, xc, yc);
    ST_PAIR(3, xd, yd);
    xa = V2_ADD(xa, V2_ADD(xc, xd));
    ya = V2_ADD(ya, V2_ADD(yc, yd));
    ST_PAIR(4, xb, yb);
    ST_PAIR(5, xc, yc);
    xb = V2_ADD(xb, xc);
    yb = V2_ADD(yb, yc);
    ST_PAIR(6, xc, yc);
    ST_PAIR(7, xd, yd);
    xb = V2_ADD(xb, V2_ADD(xc, xd));
    yb = V2_ADD(yb, V2_ADD(yc, yd));
#undef ST_PAIR
    xa = V2_ADD(xa, xb);
    ya = V2_ADD(ya, yb);
    r[0] = V2_LANE(xa, 0);
    r[1] = V2_LANE(xa, 1);
    r[2] = V2_LANE(ya, 0);
    r[3] = V2_LANE(ya, 1);
    return elapsed_bound(g, code, lo0, &r[0]);
}

/* The nf fields at q into r[0..3] (r[3] = 0 for 3 fields); the reason code.
 * Corner weights by doubling, corners summed in index order: the products
 * and sums of lutserve._interp._interp, in its order. */
static int interp(const st_grid *g, int nf, const double *q, double lo0, double *r)
{
    double wk[1 << MAX_AXES], acc[4] = {0.0, 0.0, 0.0, 0.0};
    const double *v0;
    size_t base = 0, cbase = 0;
    int d, c, k, code, N = g->ndim;
    double tt[MAX_AXES];
    if (N == 4 && nf == 4)
        return interp4(g, q, lo0, r); /* 3-D on the state axes, or a t_elapsed face */
    for (d = 0; d < N; d++) {
        long i = axis_cell(g, d, q[d], &tt[d]);
        if (i < 0) {
            r[0] = r[1] = r[2] = NAN;
            r[3] = nf == 4 ? NAN : 0.0;
            return OUT_OF_DOMAIN;
        }
        base += (size_t)i * g->ps[d];
        cbase += (size_t)i * g->cs[d];
    }
    if (N == 4) {
        /* 2-D tables with phase and speed axes (3 fields): the doubling
         * below written out, the same products in the same order (its first
         * 1.0 * u0 is u0), in registers rather than a loop over memory */
        double w2[4], w3[8], u0 = 1.0 - tt[0], u1 = 1.0 - tt[1], u2 = 1.0 - tt[2], u3 = 1.0 - tt[3];
        w2[0] = u0 * u1;
        w2[1] = tt[0] * u1;
        w2[2] = u0 * tt[1];
        w2[3] = tt[0] * tt[1];
        for (c = 0; c < 4; c++) {
            w3[c] = w2[c] * u2;
            w3[c + 4] = w2[c] * tt[2];
        }
        for (c = 0; c < 8; c++) {
            wk[c] = w3[c] * u3;
            wk[c + 8] = w3[c] * tt[3];
        }
    } else {
        wk[0] = 1.0;
        for (d = 0; d < N; d++) {
            double t = tt[d], u = 1.0 - t;
            int h = 1 << d, j;
            for (j = 0; j < h; j++) {
                double wj = wk[j];
                wk[j + h] = wj * t;
                wk[j] = wj * u;
            }
        }
    }
    code = cell_code(g->flags[cbase]);
    /* Every corner, zero weights too (Python skips them): a zero weight adds
     * +-0 to a sum that starts at +0 and is never -0 (the values are finite,
     * checked at open), so the same bits; without the branch the compiler
     * does the fields of a corner in vector registers (about 15% faster). */
    v0 = g->values + base * (size_t)nf;
    if (nf == 4) { /* constant trip counts, for the vector registers */
        for (c = 0; c < 1 << N; c++) {
            const double *v = v0 + g->corner[c] * 4u;
            for (k = 0; k < 4; k++)
                acc[k] += wk[c] * v[k];
        }
    } else {
        for (c = 0; c < 1 << N; c++) {
            const double *v = v0 + g->corner[c] * 3u;
            for (k = 0; k < 3; k++)
                acc[k] += wk[c] * v[k];
        }
    }
    code = elapsed_bound(g, code, lo0, &acc[0]);
    for (k = 0; k < 4; k++)
        r[k] = acc[k];
    return code;
}

/* interp for 2 axes and 3 fields, unrolled: the same products and sums in
 * the same order (1.0 * a == a), so the same bits (lutserve._interp._interp2);
 * the 1 kHz path of (x, xdot) tables */
static int interp2(const st_grid *g, const double *q, double lo0, double *r)
{
    double t0, t1, u0, u1, w[4], r0 = 0.0, r1 = 0.0, r2 = 0.0;
    long i = axis_cell(g, 0, q[0], &t0), j = axis_cell(g, 1, q[1], &t1);
    size_t s0 = g->ps[0], base, flat[4];
    int c, code;
    if (i < 0 || j < 0) {
        r[0] = r[1] = r[2] = NAN;
        r[3] = 0.0;
        return OUT_OF_DOMAIN;
    }
    base = (size_t)i * s0 + (size_t)j;
    code = cell_code(g->flags[(size_t)i * g->cs[0] + (size_t)j]);
    u0 = 1.0 - t0;
    u1 = 1.0 - t1;
    w[0] = u0 * u1;
    w[1] = t0 * u1;
    w[2] = u0 * t1;
    w[3] = t0 * t1;
    flat[0] = base;
    flat[1] = base + s0;
    flat[2] = base + 1;
    flat[3] = base + s0 + 1;
    for (c = 0; c < 4; c++)
        if (w[c] != 0.0) {
            const double *v = g->values + flat[c] * 3u;
            r0 += w[c] * v[0];
            r1 += w[c] * v[1];
            r2 += w[c] * v[2];
        }
    code = elapsed_bound(g, code, lo0, &r0);
    r[0] = r0;
    r[1] = r1;
    r[2] = r2;
    r[3] = 0.0;
    return code;
}

/* --- the sequential solver (lutgen._roots, _lip, _inner, _search) ------- */

static double poly(double c4, double c3, double c2, double c1, double c0, double u)
{
    return (((c4 * u + c3) * u + c2) * u + c1) * u + c0;
}

/* root of a polynomial monotone on [lo, hi] with a sign change there */
static double root_monotone(double c4, double c3, double c2, double c1, double c0, double lo,
                            double hi, double flo, double fhi)
{
    double sign = flo > 0.0 ? -1.0 : 1.0, a = lo, b = hi, fa = sign * flo, fb = sign * fhi;
    double u = a - fa * (b - a) / (fb - fa), d4 = 4.0 * c4, d3 = 3.0 * c3, d2 = 2.0 * c2;
    int it;
    if (!(a < u && u < b))
        u = 0.5 * (a + b);
    for (it = 0; it < 100; it++) {
        double f = sign * poly(c4, c3, c2, c1, c0, u), df, un;
        if (f < 0.0)
            a = u;
        else if (f > 0.0)
            b = u;
        else
            return u;
        df = sign * (((d4 * u + d3) * u + d2) * u + c1);
        un = df != 0.0 ? u - f / df : 0.5 * (a + b);
        if (!(a < un && un < b))
            un = 0.5 * (a + b);
        if (fabs(un - u) <= 1e-13 * un)
            return un;
        u = un;
    }
    return u;
}

/* interior local minimisers of P u^2 + Q/u^2 + R u + S/u on (ulo, uhi) */
static int quartic_minima(double P, double Q, double R, double S, double ulo, double uhi,
                          double *ua, double *ub)
{
    double uc = uhi, b1 = uhi, b2 = uhi, ga, gc, lo, flo;
    int k = 0, j;
    *ua = 0.0;
    *ub = 0.0;
    if (!(uhi > ulo))
        return 0;
    if (P > 0.0) {
        uc = -R / (4.0 * P);
        if (!(ulo < uc && uc < uhi))
            uc = uhi;
    }
    ga = poly(0.0, 8.0 * P, 3.0 * R, 0.0, -S, ulo);
    gc = poly(0.0, 8.0 * P, 3.0 * R, 0.0, -S, uc);
    if ((ga < 0.0 && 0.0 < gc) || (gc < 0.0 && 0.0 < ga))
        b1 = root_monotone(0.0, 8.0 * P, 3.0 * R, 0.0, -S, ulo, uc, ga, gc);
    if (uc < uhi) {
        double gb = poly(0.0, 8.0 * P, 3.0 * R, 0.0, -S, uhi);
        if ((gc < 0.0 && 0.0 < gb) || (gb < 0.0 && 0.0 < gc)) {
            double r = root_monotone(0.0, 8.0 * P, 3.0 * R, 0.0, -S, uc, uhi, gc, gb);
            if (b1 < uhi)
                b2 = r;
            else
                b1 = r;
        }
    }
    lo = ulo;
    flo = poly(2.0 * P, R, 0.0, -S, -2.0 * Q, lo);
    for (j = 0; j < 3; j++) {
        double hi = j == 0 ? b1 : (j == 1 ? b2 : uhi), fhi;
        if (hi <= lo)
            continue;
        fhi = poly(2.0 * P, R, 0.0, -S, -2.0 * Q, hi);
        if (flo < 0.0 && 0.0 < fhi) {
            double r = root_monotone(2.0 * P, R, 0.0, -S, -2.0 * Q, lo, hi, flo, fhi);
            if (k == 0)
                *ua = r;
            else
                *ub = r;
            k++;
        }
        lo = hi;
        flo = fhi;
        if (lo >= uhi)
            break;
    }
    return k;
}

static double sq(double a) { return a * a; }

static double clip(double p, double lo, double hi)
{
    if (p > hi)
        return hi;
    if (p < lo)
        return lo;
    return p;
}

/* LIP state after a step with C = cosh(T/T_c), S = sinh(T/T_c) */
static void propagate(double x, double v, double C, double S, double Tc, double *x1, double *v1)
{
    *x1 = C * x + Tc * S * v;
    *v1 = S * x / Tc + C * v;
}

/* weighted least-squares foothold, unclipped */
static double p_ls_to(double v1, double C1, double S1, double wx, double wv, double tx,
                      double tv, double Tc)
{
    double e0 = Tc * S1 * v1 - tx, e1 = C1 * v1 - tv;
    double D = wx * C1 * C1 + wv * S1 * S1 / (Tc * Tc);
    return (wx * C1 * e0 + wv * (S1 / Tc) * e1) / D;
}

static void coeffs_to(double a, double b, double wx, double wv, double tx, double tv, double Tc,
                      double *P, double *Q, double *R, double *S)
{
    double aa = a / Tc, bb = -b / Tc;
    *P = wx * a * a + wv * aa * aa;
    *Q = wx * b * b + wv * bb * bb;
    *R = 2.0 * (wx * a * (-tx) + wv * aa * (-tv));
    *S = 2.0 * (wx * b * (-tx) + wv * bb * (-tv));
}

/* first-step error of T_s0 (dims 2: sagittal; 4: both planes) */
static double stage1_cost(const double *st, int dims, double T0, const double *prm)
{
    double Tc = prm[TC], C0 = cosh(T0 / Tc), S0 = sinh(T0 / Tc), x1, v1, y1, w1, J;
    propagate(st[0], st[1], C0, S0, Tc, &x1, &v1);
    J = prm[W1X] * sq(x1 - prm[XD]) + prm[W1V] * sq(v1 - prm[VD]);
    if (dims == 2)
        return J;
    propagate(st[2], st[3], C0, S0, Tc, &y1, &w1);
    return J + prm[W1YX] * sq(y1 - prm[YR]) + prm[W1YV] * sq(w1 - prm[VYR]);
}

/* exact minimiser over T_s0 in [lo0, T_max] of the first-step error */
static double stage1_T0(const double *st, int dims, double lo0, const double *prm)
{
    double Tc = prm[TC], T_max = prm[TMAX], P, Q, R, S, ua, ub, best, f, best_T0 = lo0;
    int n, i;
    coeffs_to(0.5 * (st[0] + Tc * st[1]), 0.5 * (st[0] - Tc * st[1]), prm[W1X], prm[W1V],
              prm[XD], prm[VD], Tc, &P, &Q, &R, &S);
    if (dims == 4) {
        double Py, Qy, Ry, Sy;
        coeffs_to(0.5 * (st[2] + Tc * st[3]), 0.5 * (st[2] - Tc * st[3]), prm[W1YX], prm[W1YV],
                  prm[YR], prm[VYR], Tc, &Py, &Qy, &Ry, &Sy);
        P = P + Py;
        Q = Q + Qy;
        R = R + Ry;
        S = S + Sy;
    }
    n = quartic_minima(P, Q, R, S, exp(lo0 / Tc), exp(T_max / Tc), &ua, &ub);
    best = stage1_cost(st, dims, lo0, prm);
    f = stage1_cost(st, dims, T_max, prm);
    if (f < best) {
        best = f;
        best_T0 = T_max;
    }
    for (i = 0; i < n; i++) {
        double T0 = fmin(fmax(Tc * log(i == 0 ? ua : ub), lo0), T_max);
        f = stage1_cost(st, dims, T0, prm);
        if (f < best) {
            best = f;
            best_T0 = T0;
        }
    }
    return best_T0;
}

/* the sequential footholds for fixed T_s1 (Q / Qy-weighted, clipped) */
static void seq_footholds(const double *v1, int dims, double C1, double S1, const double *prm,
                          double *px, double *py)
{
    double Tc = prm[TC];
    *px = clip(p_ls_to(v1[0], C1, S1, prm[QX], prm[QV], prm[XD], prm[VD], Tc), prm[PLO],
               prm[LMAX]);
    *py = 0.0;
    if (dims == 4)
        *py = clip(p_ls_to(v1[1], C1, S1, prm[QYX], prm[QYV], prm[YL], prm[VYL], Tc),
                   prm[LYMIN], prm[LYMAX]);
}

/* the stage-2 cost: second-step error(s) with the sequential footholds */
/* seq_stage2 from C1 = cosh(T1 / Tc), S1 = sinh(T1 / Tc) */
static double seq_stage2_cs(const double *v1, int dims, double C1, double S1, const double *prm)
{
    double Tc = prm[TC], px, py, x2, v2, y2, w2, J;
    seq_footholds(v1, dims, C1, S1, prm, &px, &py);
    propagate(-px, v1[0], C1, S1, Tc, &x2, &v2);
    J = prm[W2X] * sq(x2 - prm[XD]) + prm[W2V] * sq(v2 - prm[VD]);
    if (dims == 2)
        return J;
    propagate(-py, v1[1], C1, S1, Tc, &y2, &w2);
    return J + prm[W2YX] * sq(y2 - prm[YL]) + prm[W2YV] * sq(w2 - prm[VYL]);
}

static double seq_stage2(const double *v1, int dims, double T1, const double *prm)
{
    return seq_stage2_cs(v1, dims, cosh(T1 / prm[TC]), sinh(T1 / prm[TC]), prm);
}

static int seq_stage2_dc(const double *v1, int dims, double C1, double S1, const double *prm,
                         int cases, double *J, double *dJ);

static double cone_stage2_value(const double *v1, int planes, double T1, double m,
                                const double *prm);

/* the stage-2 cost at T1, the footholds' cases decided (cases -1) or imposed
 * (lutgen._search._stage2_value); cases -2: inside the cone of prm[CONE]
 * (lutgen._cone.cone_stage2_value) */
static double stage2_value(const double *v1, int dims, double T1, const double *prm, int cases)
{
    double J, dJ;
    if (cases == -2)
        return cone_stage2_value(v1, dims / 2, T1, prm[CONE], prm);
    if (cases < 0)
        return seq_stage2(v1, dims, T1, prm);
    (void)seq_stage2_dc(v1, dims, cosh(T1 / prm[TC]), sinh(T1 / prm[TC]), prm, cases, &J, &dJ);
    return J;
}

/* bounded Brent minimisation of the stage-2 cost on [a, b] */
static double brent(const double *v1, int dims, const double *prm, double a, double b,
                    int cases, double *fout)
{
    const double golden = 0.3819660112501051;
    double xm = a + golden * (b - a), w = xm, v = xm, fx, fw, fv, d = 0.0, e = 0.0;
    int it;
    fx = stage2_value(v1, dims, xm, prm, cases);
    fw = fx;
    fv = fx;
    for (it = 0; it < 200; it++) {
        double mid = 0.5 * (a + b), tol1 = XTOL + 1e-10 * fabs(xm), tol2 = 2.0 * tol1, u, fu;
        int use_golden = 1;
        if (fabs(xm - mid) <= tol2 - 0.5 * (b - a))
            break;
        if (fabs(e) > tol1) {
            double r = (xm - w) * (fx - fv), q = (xm - v) * (fx - fw), pp, etemp;
            pp = (xm - v) * q - (xm - w) * r;
            q = 2.0 * (q - r);
            if (q > 0.0)
                pp = -pp;
            q = fabs(q);
            etemp = e;
            e = d;
            if (fabs(pp) < fabs(0.5 * q * etemp) && pp > q * (a - xm) && pp < q * (b - xm)) {
                d = pp / q;
                u = xm + d;
                if (u - a < tol2 || b - u < tol2)
                    d = mid >= xm ? tol1 : -tol1;
                use_golden = 0;
            }
        }
        if (use_golden) {
            e = xm >= mid ? a - xm : b - xm;
            d = golden * e;
        }
        if (fabs(d) >= tol1)
            u = xm + d;
        else
            u = xm + (d > 0 ? tol1 : -tol1);
        fu = stage2_value(v1, dims, u, prm, cases);
        if (fu <= fx) {
            if (u >= xm)
                a = xm;
            else
                b = xm;
            v = w;
            fv = fw;
            w = xm;
            fw = fx;
            xm = u;
            fx = fu;
        } else {
            if (u < xm)
                a = u;
            else
                b = u;
            if (fu <= fw || w == xm) {
                v = w;
                fv = fw;
                w = u;
                fw = fu;
            } else if (fu <= fv || v == xm || v == w) {
                v = u;
                fv = fu;
            }
        }
    }
    *fout = fx;
    return xm;
}

/* one plane's stage-2 cost, its derivative in T_s1 and the foothold's case
 * (-1 at lo, 1 at hi, 0 free; c = 2 decides it, else it is imposed)
 * (lutgen._lip._stage2_plane_dc: the same expressions in the same order) */
static int stage2_plane_dc(double v1, double C1, double S1, double qx, double qv, double tx,
                           double tv, double lo, double hi, double wx, double wv, double Tc,
                           int c, double *J, double *dJ)
{
    double iT = 1.0 / Tc, ST = S1 * iT, CT = C1 * iT;
    double e0 = Tc * S1 * v1 - tx, e1 = C1 * v1 - tv;
    double iD = 1.0 / (qx * C1 * C1 + qv * ST * ST);
    double p = (qx * C1 * e0 + qv * ST * e1) * iD, dp = 0.0, x2, v2, dx2, dv2;
    if (c == 2)
        c = p > hi ? 1 : (p < lo ? -1 : 0);
    if (c == 1) {
        p = hi;
    } else if (c == -1) {
        p = lo;
    } else {
        double dN = qx * (ST * e0 + C1 * C1 * v1) + qv * (CT * iT * e1 + ST * ST * v1);
        double dD = 2.0 * C1 * S1 * iT * (qx + qv * iT * iT);
        dp = (dN - p * dD) * iD;
    }
    x2 = e0 - C1 * p; /* x_2 - tx */
    v2 = e1 - ST * p; /* xdot_2 - tv */
    dx2 = -ST * p - C1 * dp + C1 * v1;
    dv2 = -CT * iT * p - ST * dp + ST * v1;
    *J = wx * sq(x2) + wv * sq(v2);
    *dJ = 2.0 * wx * x2 * dx2 + 2.0 * wv * v2 * dv2;
    return c;
}

/* the stage-2 cost and its derivative, the footholds' cases decided (cases -1)
 * or imposed, coded (c_x + 1) + 3 (c_y + 1); returns the cases
 * (lutgen._lip.seq_stage2_dc_any) */
static int seq_stage2_dc(const double *v1, int dims, double C1, double S1, const double *prm,
                         int cases, double *J, double *dJ)
{
    double Tc = prm[TC], Jy, dJy;
    int cx = cases < 0 ? 2 : cases % 3 - 1, cy;
    cx = stage2_plane_dc(v1[0], C1, S1, prm[QX], prm[QV], prm[XD], prm[VD], prm[PLO],
                         prm[LMAX], prm[W2X], prm[W2V], Tc, cx, J, dJ);
    if (dims == 2)
        return cx + 1;
    cy = cases < 0 ? 2 : cases / 3 - 1;
    cy = stage2_plane_dc(v1[1], C1, S1, prm[QYX], prm[QYV], prm[YL], prm[VYL], prm[LYMIN],
                         prm[LYMAX], prm[W2YX], prm[W2YV], Tc, cy, &Jy, &dJy);
    *J = *J + Jy;
    *dJ = *dJ + dJy;
    return (cx + 1) + 3 * (cy + 1);
}

/* Illinois false position on the stage-2 derivative on [a, b], ga < 0 < gb
 * (lutgen._search._falsi_stage2) */
static double falsi_stage2(const double *v1, int dims, const double *prm, double a, double b,
                           double ga, double gb, int cases, double *fout)
{
    double Tc = prm[TC], t = a, J = INFINITY, g, u, iu;
    int side = 0, it;
    for (it = 0; it < 60; it++) {
        t = (a * gb - b * ga) / (gb - ga);
        if (!(a < t && t < b))
            t = 0.5 * (a + b);
        u = exp(t / Tc); /* cosh and sinh from one exp */
        iu = 1.0 / u;
        (void)seq_stage2_dc(v1, dims, 0.5 * (u + iu), 0.5 * (u - iu), prm, cases, &J, &g);
        if (g < 0.0) {
            a = t;
            ga = g;
            if (side == -1)
                gb *= 0.5;
            side = -1;
        } else if (g > 0.0) {
            b = t;
            gb = g;
            if (side == 1)
                ga *= 0.5;
            side = 1;
        } else {
            break;
        }
        if (b - a <= XTOL)
            break;
    }
    *fout = J;
    return t;
}

/* the stage-2 T_s1: a grid, then false position on the best grid minima */
/* the grid of search_T1_stage2 (lutgen._search.stage2_grid), at st_open */
static void stage2_grid(const double *prm, double g[6][N_SEQ_GRID])
{
    int i;
    for (i = 0; i < N_SEQ_GRID; i++) {
        double T = prm[TMIN] + (prm[TMAX] - prm[TMIN]) * (double)i / (double)(N_SEQ_GRID - 1);
        g[0][i] = T;
        g[1][i] = cosh(T / prm[TC]);
        g[2][i] = sinh(T / prm[TC]);
        g[3][i] = prm[TC] * g[2][i];
        g[4][i] = g[2][i] / prm[TC];
        g[5][i] = g[4][i] * g[4][i];
    }
}

/* the roots of c4 u^4 + ... + c0 strictly inside (lo, hi), increasing, written
 * to out[n..]; returns n plus their count (lutgen._roots.quartic_roots) */
static int quartic_roots(double c4, double c3, double c2, double c1, double c0, double lo,
                         double hi, double *out, int n)
{
    double A = 6.0 * c4, B = 3.0 * c3, s1 = hi, s2 = hi, m[4], a, b, fa, fb;
    int nm = 0, j;
    if (A != 0.0) {
        double disc = B * B - 4.0 * A * c2;
        if (disc > 0.0) {
            double q = -0.5 * (B + copysign(sqrt(disc), B)), r1 = q / A;
            double r2 = q != 0.0 ? c2 / q : r1;
            s1 = r2 < r1 ? r2 : r1;
            s2 = r2 > r1 ? r2 : r1;
        }
    } else if (B != 0.0) {
        s1 = -c2 / B;
    }
    a = lo;
    fa = poly(0.0, 4.0 * c4, 3.0 * c3, 2.0 * c2, c1, a);
    for (j = 0; j < 3; j++) {
        b = j == 0 ? s1 : (j == 1 ? s2 : hi);
        if (lo > b)
            b = lo;
        if (hi < b)
            b = hi;
        if (b <= a)
            continue;
        fb = poly(0.0, 4.0 * c4, 3.0 * c3, 2.0 * c2, c1, b);
        if ((fa < 0.0 && 0.0 < fb) || (fb < 0.0 && 0.0 < fa))
            m[nm++] = root_monotone(0.0, 4.0 * c4, 3.0 * c3, 2.0 * c2, c1, a, b, fa, fb);
        a = b;
        fa = fb;
    }
    a = lo;
    fa = poly(c4, c3, c2, c1, c0, a);
    for (j = 0; j <= nm; j++) {
        b = j < nm ? m[j] : hi;
        if (b <= a)
            continue;
        fb = poly(c4, c3, c2, c1, c0, b);
        if ((fa < 0.0 && 0.0 < fb) || (fb < 0.0 && 0.0 < fa))
            out[n++] = root_monotone(c4, c3, c2, c1, c0, a, b, fa, fb);
        a = b;
        fa = fb;
    }
    return n;
}

/* the u = exp(T_s1 / T_c) in (ulo, uhi) where one plane's least-squares
 * foothold meets lo or hi (lutgen._search._plane_knots) */
static int plane_knots(double v1, double qx, double qv, double tx, double tv, double lo,
                       double hi, double Tc, double ulo, double uhi, double *out, int n)
{
    double al = v1 * (qx * Tc + qv / Tc), be = qv * tv / Tc, ga = qv / (Tc * Tc), k = qx + ga;
    double bounds[2];
    int j;
    bounds[0] = lo;
    bounds[1] = hi;
    for (j = 0; j < 2; j++) {
        double b = bounds[j];
        n = quartic_roots(al - b * k, -2.0 * (qx * tx + be), -2.0 * b * (qx - ga),
                          2.0 * (be - qx * tx), -al - b * k, ulo, uhi, out, n);
    }
    return n;
}

/* whether plane 0 (sagittal) or 1 (lateral, 3-D only) weighs its foothold by
 * a Q other than its cost's W2 (lutgen._search._own_q) */
static int own_q(int dims, const double *prm, int plane)
{
    if (plane == 0)
        return prm[QX] != prm[W2X] || prm[QV] != prm[W2V];
    return dims == 4 && (prm[QYX] != prm[W2YX] || prm[QYV] != prm[W2YV]);
}

/* the T_s1 in (T_min, T_max) where a plane's foothold meets a bound, sorted
 * (lutgen._search._clip_knots) */
static int clip_knots(const double *v1, int dims, const double *prm, double *out)
{
    double Tc = prm[TC], ulo = exp(prm[TMIN] / Tc), uhi = exp(prm[TMAX] / Tc);
    int n = 0, i, j;
    if (own_q(dims, prm, 0))
        n = plane_knots(v1[0], prm[QX], prm[QV], prm[XD], prm[VD], prm[PLO], prm[LMAX], Tc,
                        ulo, uhi, out, n);
    if (own_q(dims, prm, 1))
        n = plane_knots(v1[1], prm[QYX], prm[QYV], prm[YL], prm[VYL], prm[LYMIN],
                        prm[LYMAX], Tc, ulo, uhi, out, n);
    for (i = 0; i < n; i++)
        out[i] = Tc * log(out[i]);
    for (i = 1; i < n; i++) {
        double x = out[i];
        for (j = i - 1; j >= 0 && out[j] > x; j--)
            out[j + 1] = out[j];
        out[j + 1] = x;
    }
    return n;
}

/* where the cubic Hermite fit of (H, H') on an interval of length h has its
 * interior minimum, as a fraction of it; NaN if none (lutgen._search._hermite_min) */
static double hermite_min(double H0, double H1, double g0, double g1, double h)
{
    double m0 = g0 * h, m1 = g1 * h, A = 6.0 * H0 + 3.0 * m0 - 6.0 * H1 + 3.0 * m1;
    double B = -6.0 * H0 - 4.0 * m0 + 6.0 * H1 - 2.0 * m1, C = m0, disc, sq_, t[2];
    int j;
    if (A == 0.0) {
        if (B > 0.0 && 0.0 < -C / B && -C / B < 1.0)
            return -C / B;
        return NAN;
    }
    disc = B * B - 4.0 * A * C;
    if (disc < 0.0)
        return NAN;
    sq_ = sqrt(disc);
    t[0] = (-B - sq_) / (2.0 * A);
    t[1] = (-B + sq_) / (2.0 * A);
    for (j = 0; j < 2; j++)
        if (0.0 < t[j] && t[j] < 1.0 && 2.0 * A * t[j] + B > 0.0)
            return t[j];
    return NAN;
}

/* the indices of the k smallest keys, smallest first, NaN last, ties in index
 * order (lutgen._search._best_first) */
static int best_first(const double *keys, int n, int k, int *out)
{
    int j, i, m;
    if (k > n)
        k = n;
    for (j = 0; j < k; j++) {
        int best = -1;
        for (i = 0; i < n; i++) {
            int taken = 0;
            for (m = 0; m < j; m++)
                if (out[m] == i)
                    taken = 1;
            if (taken)
                continue;
            if (best < 0 || keys[i] < keys[best] || (isnan(keys[best]) && !isnan(keys[i])))
                best = i;
        }
        out[j] = best;
    }
    return k;
}

/* the stage 2 with clip breakpoints kn[0..nk) (lutgen._search._search_pieces) */
static double search_pieces(const double *v1, int dims, const double *prm,
                            const double g[6][N_SEQ_GRID], const double *kn, int nk)
{
    double Tc = prm[TC], T[N_SEQ_GRID + 16], J[N_SEQ_GRID + 16], gl[N_SEQ_GRID + 16];
    double gr[N_SEQ_GRID + 16], key[N_SEQ_GRID + 16], best_T1, best_f, dummy;
    int cs[N_SEQ_GRID + 16], knot[N_SEQ_GRID + 16], cand[N_SEQ_GRID + 16];
    int order[N_REFINE], m = 0, k = 0, i, j, nc = 0, no;
    for (i = 0; i < N_SEQ_GRID; i++) {
        for (; k < nk && kn[k] < g[0][i]; k++)
            if (m > 0 && kn[k] > T[m - 1]) { /* inside the grid's span; twice is once */
                T[m] = kn[k];
                knot[m] = 1;
                m++;
            }
        while (k < nk && kn[k] == g[0][i])
            k++;
        cs[m] = seq_stage2_dc(v1, dims, g[1][i], g[2][i], prm, -1, &J[m], &gl[m]);
        gr[m] = gl[m];
        T[m] = g[0][i];
        knot[m] = 0;
        m++;
    }
    for (i = 1; i < m - 1; i++) {
        int left, right;
        double C1, S1, t;
        if (!knot[i])
            continue;
        if (knot[i - 1]) {
            t = 0.5 * (T[i - 1] + T[i]);
            left = seq_stage2_dc(v1, dims, cosh(t / Tc), sinh(t / Tc), prm, -1, &dummy, &dummy);
        } else {
            left = cs[i - 1];
        }
        if (knot[i + 1]) {
            t = 0.5 * (T[i] + T[i + 1]);
            right = seq_stage2_dc(v1, dims, cosh(t / Tc), sinh(t / Tc), prm, -1, &dummy,
                                  &dummy);
        } else {
            right = cs[i + 1];
        }
        C1 = cosh(T[i] / Tc);
        S1 = sinh(T[i] / Tc);
        (void)seq_stage2_dc(v1, dims, C1, S1, prm, left, &J[i], &gl[i]);
        (void)seq_stage2_dc(v1, dims, C1, S1, prm, right, &dummy, &gr[i]);
        cs[i] = right;
    }
    best_T1 = T[0];
    best_f = J[0];
    for (i = 1; i < m; i++)
        if (J[i] < best_f) {
            best_f = J[i];
            best_T1 = T[i];
        }
    for (i = 0; i < m - 1; i++)
        if ((gr[i] < 0.0 && 0.0 < gl[i + 1])
            || !isnan(hermite_min(J[i], J[i + 1], gr[i], gl[i + 1], T[i + 1] - T[i]))) {
            cand[nc] = i;
            key[nc] = J[i] < J[i + 1] ? J[i] : J[i + 1];
            nc++;
        }
    no = best_first(key, nc, N_REFINE, order);
    for (j = 0; j < no; j++) {
        double T1, f;
        i = cand[order[j]];
        if (gr[i] < 0.0 && 0.0 < gl[i + 1])
            T1 = falsi_stage2(v1, dims, prm, T[i], T[i + 1], gr[i], gl[i + 1], cs[i], &f);
        else
            T1 = brent(v1, dims, prm, T[i], T[i + 1], cs[i], &f);
        if (f < best_f) {
            best_f = f;
            best_T1 = T1;
        }
    }
    return best_T1;
}

/* one plane's stage-2 cost at grid point i, from the grid's rows C1, T_c S1,
 * S1 / T_c and (S1 / T_c)^2 (lutgen._lip._stage2_plane_grid) */
static double plane_grid_value(double v1, const double g[6][N_SEQ_GRID], int i, double qx,
                               double qv, double tx, double tv, double lo, double hi,
                               double wx, double wv)
{
    double C = g[1][i], ST = g[4][i];
    double e0 = g[3][i] * v1 - tx, e1 = C * v1 - tv;
    double p = clip((qx * C * e0 + qv * ST * e1) / (qx * C * C + qv * g[5][i]), lo, hi);
    return wx * sq(e0 - C * p) + wv * sq(e1 - ST * p);
}

/* the stage-2 cost at grid point i (lutgen._lip.seq_stage2_grid_any) */
static double grid_value(const double *v1, int dims, const double g[6][N_SEQ_GRID], int i,
                         const double *prm)
{
    double J = plane_grid_value(v1[0], g, i, prm[QX], prm[QV], prm[XD], prm[VD], prm[PLO],
                                prm[LMAX], prm[W2X], prm[W2V]);
    if (dims == 2)
        return J;
    return J + plane_grid_value(v1[1], g, i, prm[QYX], prm[QYV], prm[YL], prm[VYL],
                                prm[LYMIN], prm[LYMAX], prm[W2YX], prm[W2YV]);
}

static double search_T1_stage2(const double *v1, int dims, const double *prm,
                               const double g[6][N_SEQ_GRID])
{
    double T_min = prm[TMIN], T_max = prm[TMAX], vals[N_SEQ_GRID];
    const double *grid = g[0];
    double best_T1, best_f;
    int cand[N_SEQ_GRID], nc = 0, i, j;
    if (!(T_max > T_min))
        return T_min;
    if (own_q(dims, prm, 0) || own_q(dims, prm, 1)) { /* the clip breakpoints, where the cost has kinks */
        double kn[16];
        int nk = clip_knots(v1, dims, prm, kn);
        if (nk)
            return search_pieces(v1, dims, prm, g, kn, nk);
    }
    for (i = 0; i < N_SEQ_GRID; i++)
        vals[i] = grid_value(v1, dims, g, i, prm);
    for (i = 0; i < N_SEQ_GRID; i++) {
        double left = i > 0 ? vals[i - 1] : INFINITY;
        double right = i < N_SEQ_GRID - 1 ? vals[i + 1] : INFINITY;
        if (vals[i] <= left && vals[i] <= right) {
            /* insertion by value, stable: the candidates best first */
            for (j = nc; j > 0 && vals[cand[j - 1]] > vals[i]; j--)
                cand[j] = cand[j - 1];
            cand[j] = i;
            nc++;
        }
    }
    if (nc == 0) /* every value NaN: the LIP overflowed (search_T1_stage2_on) */
        return T_min;
    best_T1 = grid[cand[0]];
    best_f = vals[cand[0]];
    /* each candidate refined on the side its derivative points to
     * (lutgen._search.search_T1_stage2_fast) */
    for (j = 0; j < (nc < N_REFINE ? nc : N_REFINE); j++) {
        int c = cand[j], k, a, b;
        double f, T1, Jc, di, dk, ga, gb;
        (void)seq_stage2_dc(v1, dims, g[1][c], g[2][c], prm, -1, &Jc, &di);
        if (di == 0.0)
            continue;
        k = di < 0.0 ? c + 1 : c - 1;
        if (k < 0 || k >= N_SEQ_GRID) /* rising at T_min or falling at T_max */
            continue;
        (void)seq_stage2_dc(v1, dims, g[1][k], g[2][k], prm, -1, &Jc, &dk);
        a = k > c ? c : k;
        b = k > c ? k : c;
        ga = k > c ? di : dk;
        gb = k > c ? dk : di;
        if (ga < 0.0 && 0.0 < gb)
            T1 = falsi_stage2(v1, dims, prm, grid[a], grid[b], ga, gb, -1, &f);
        else /* no sign change beside it: a kink, or two stationary points */
            T1 = brent(v1, dims, prm, grid[c > 0 ? c - 1 : 0],
                       grid[c < N_SEQ_GRID - 1 ? c + 1 : N_SEQ_GRID - 1], -1, &f);
        if (f < best_f) {
            best_f = f;
            best_T1 = T1;
        }
    }
    return best_T1;
}

/* the sequential plan of a (right-stance) state: out = T_s0, T_s1, p_x, p_y */
static void solve_sequential(const double *st, int dims, double lo0, const double *prm,
                             const double g[6][N_SEQ_GRID], double *out)
{
    double Tc = prm[TC], T0 = stage1_T0(st, dims, lo0, prm), C0 = cosh(T0 / Tc),
           S0 = sinh(T0 / Tc), v[2] = {0.0, 0.0}, x1, T1, px, py;
    propagate(st[0], st[1], C0, S0, Tc, &x1, &v[0]);
    if (dims == 4)
        propagate(st[2], st[3], C0, S0, Tc, &x1, &v[1]);
    T1 = search_T1_stage2(v, dims, prm, g);
    seq_footholds(v, dims, cosh(T1 / Tc), sinh(T1 / Tc), prm, &px, &py);
    out[0] = T0;
    out[1] = T1;
    out[2] = px;
    out[3] = py;
}

/* --- the friction cone (lutgen.solvers._cone, _kernels._cone_sequential) --- */

/* A query's mu keeps the CoM within m = mu z_c of the stance foot over the
 * rest of this step and the whole next one (docs/solvers.md, "The friction
 * cone"); each function below is the Python one of the same name, the same
 * expressions in the same order. ab[k] = (a, b) of plane k: x_1 = a u + b/u,
 * u = exp(T_s0 / T_c). */

/* plane k's (p_lo, p_hi, W1x, W1v, W2x, W2v, Qx, Qv, t1x, t1v, t2x, t2v) */
static void cone_plane(const double *prm, int k, double *pl)
{
    static const int idx[2][12] = {
        {PLO, LMAX, W1X, W1V, W2X, W2V, QX, QV, XD, VD, XD, VD},
        {LYMIN, LYMAX, W1YX, W1YV, W2YX, W2YV, QYX, QYV, YR, VYR, YL, VYL}};
    int j;
    for (j = 0; j < 12; j++)
        pl[j] = prm[idx[k][j]];
}

/* the roots of A u^2 + B u + C strictly inside (lo, hi), appended at out[n] */
static int quad_roots(double A, double B, double C, double lo, double hi, double *out, int n)
{
    double disc, q, r1, r2;
    if (A == 0.0) {
        if (B != 0.0) {
            double r = -C / B;
            if (lo < r && r < hi)
                out[n++] = r;
        }
        return n;
    }
    disc = B * B - 4.0 * A * C;
    if (disc < 0.0)
        return n;
    q = -0.5 * (B + copysign(sqrt(disc), B));
    r1 = q / A;
    r2 = q != 0.0 ? C / q : r1;
    if (lo < r1 && r1 < hi)
        out[n++] = r1;
    if (r2 != r1 && lo < r2 && r2 < hi)
        out[n++] = r2;
    return n;
}

static void cone_window(double C1, double S1, double m, double lo, double hi, double Tc,
                        double *vlo, double *vhi)
{
    double TS;
    lo = lo > -m ? lo : -m;
    hi = hi < m ? hi : m;
    if (lo > hi) {
        *vlo = INFINITY;
        *vhi = -INFINITY;
        return;
    }
    TS = Tc * S1;
    *vlo = (C1 * lo - m) / TS;
    *vhi = (C1 * hi + m) / TS;
}

static int cone_inside_u(double ab[2][2], int planes, double u, double m,
                         double win[2][2], double Tc)
{
    int k;
    for (k = 0; k < planes; k++) {
        double x1 = ab[k][0] * u + ab[k][1] / u, v1 = (ab[k][0] * u - ab[k][1] / u) / Tc;
        if (!(fabs(x1) <= m && win[k][0] <= v1 && v1 <= win[k][1]))
            return 0;
    }
    return 1;
}

/* the intervals of u in [ulo, uhi] ending inside in every plane (cone_intervals) */
static int cone_intervals(double ab[2][2], int planes, double m, double win[2][2],
                          double Tc, double ulo, double uhi, double iv[][2])
{
    double pts[2 + 16];
    int n = 1, k, i, j, c = 0;
    if (!(uhi > ulo)) {
        if (cone_inside_u(ab, planes, ulo, m, win, Tc)) {
            iv[0][0] = ulo;
            iv[0][1] = ulo;
            return 1;
        }
        return 0;
    }
    pts[0] = ulo;
    for (k = 0; k < planes; k++) {
        double a = ab[k][0], b = ab[k][1];
        if (win[k][0] > win[k][1])
            return 0;
        n = quad_roots(a, -m, b, ulo, uhi, pts, n);
        n = quad_roots(a, m, b, ulo, uhi, pts, n);
        n = quad_roots(a, -Tc * win[k][1], -b, ulo, uhi, pts, n);
        n = quad_roots(a, -Tc * win[k][0], -b, ulo, uhi, pts, n);
    }
    for (i = 2; i < n; i++) {
        double x = pts[i];
        j = i - 1;
        while (j >= 1 && pts[j] > x) {
            pts[j + 1] = pts[j];
            j--;
        }
        pts[j + 1] = x;
    }
    pts[n++] = uhi;
    for (i = 0; i < n - 1; i++) {
        double ua = pts[i], ub = pts[i + 1];
        if (!(ub > ua))
            continue;
        if (cone_inside_u(ab, planes, 0.5 * (ua + ub), m, win, Tc)) {
            if (c > 0 && iv[c - 1][1] == ua) {
                iv[c - 1][1] = ub;
            } else {
                iv[c][0] = ua;
                iv[c][1] = ub;
                c++;
            }
        }
    }
    return c;
}

static void cone_windows(double C1, double S1, double m, const double *prm, int planes,
                         double win[2][2])
{
    double pl[12];
    int k;
    for (k = 0; k < planes; k++) {
        cone_plane(prm, k, pl);
        cone_window(C1, S1, m, pl[0], pl[1], prm[TC], &win[k][0], &win[k][1]);
    }
}

static int cone_any_plan(double ab[2][2], int planes, double m, double T1, double ulo,
                         double uhi, const double *prm)
{
    double win[2][2], iv[2 + 16][2], Tc = prm[TC];
    cone_windows(cosh(T1 / Tc), sinh(T1 / Tc), m, prm, planes, win);
    return cone_intervals(ab, planes, m, win, Tc, ulo, uhi, iv) > 0;
}

static int cone_holds(const double *v1, int planes, double T1, double m, const double *prm)
{
    double Tc = prm[TC], C1 = cosh(T1 / Tc), S1 = sinh(T1 / Tc), pl[12], vlo, vhi;
    int k;
    for (k = 0; k < planes; k++) {
        cone_plane(prm, k, pl);
        cone_window(C1, S1, m, pl[0], pl[1], Tc, &vlo, &vhi);
        if (!(vlo <= v1[k] && v1[k] <= vhi))
            return 0;
    }
    return 1;
}

enum { CONE_RADIUS, CONE_SPAN, CONE_WINDOW };

static int cone_test(int kind, double z, double ab[2][2], int planes, const double *v1,
                     double m, double ulo, double uhi, const double *prm)
{
    if (kind == CONE_RADIUS)
        return cone_any_plan(ab, planes, z, prm[TMIN], ulo, uhi, prm);
    if (kind == CONE_SPAN)
        return cone_any_plan(ab, planes, m, z, ulo, uhi, prm);
    return cone_holds(v1, planes, z, m, prm);
}

static int cone_test_at(int kind, double z, double a, double b, double ab[2][2],
                        int planes, const double *v1, double m, double ulo, double uhi,
                        const double *prm)
{
    int up = kind == CONE_RADIUS;
    if (z <= a)
        return !up;
    if (z >= b)
        return up;
    return cone_test(kind, z, ab, planes, v1, m, ulo, uhi, prm);
}

/* the edge of a search's test, to the last bit, along the plain bisection's
 * path, the tests outside the bracket CONE_FUZZ around est skipped (_edge) */
static double cone_edge(int kind, double lo, double hi, double est, double ab[2][2],
                        int planes, const double *v1, double m, double ulo, double uhi,
                        const double *prm)
{
    int up = kind == CONE_RADIUS, i;
    double a = -INFINITY, b = INFINITY;
    if (fabs(est) < INFINITY) {
        double d = CONE_FUZZ * fabs(est);
        for (i = 0; i < 4; i++) {
            if (cone_test(kind, est - d, ab, planes, v1, m, ulo, uhi, prm) != up
                && cone_test(kind, est + d, ab, planes, v1, m, ulo, uhi, prm) == up) {
                a = est - d;
                b = est + d;
                break;
            }
            d *= 64.0;
        }
    }
    if (hi == INFINITY) {
        hi = 2.0 * lo;
        for (i = 0; i < 2000; i++) {
            if (cone_test_at(kind, hi, a, b, ab, planes, v1, m, ulo, uhi, prm))
                break;
            lo = hi;
            hi *= 2.0;
        }
    }
    for (i = 0; i < 200; i++) {
        double mid = 0.5 * (lo + hi);
        if (!(lo < mid && mid < hi))
            break;
        if (cone_test_at(kind, mid, a, b, ab, planes, v1, m, ulo, uhi, prm) == up)
            hi = mid;
        else
            lo = mid;
    }
    return up ? hi : lo;
}

/* min over u of the maximum of the pieces pc[j] = (alpha, beta, gamma) and floor */
static double cone_pieces_min(double pc[12][3], int n, double floor_, double ulo,
                              double uhi)
{
    double cand[2 + 12 + 12 * 11], best = INFINITY;
    int c = 2, i, j;
    cand[0] = ulo;
    cand[1] = uhi;
    for (i = 0; i < n; i++) {
        if (pc[i][0] > 0.0 && pc[i][1] > 0.0) {
            double u = sqrt(pc[i][1] / pc[i][0]);
            if (ulo < u && u < uhi)
                cand[c++] = u;
        }
        for (j = i + 1; j < n; j++)
            c = quad_roots(pc[i][0] - pc[j][0], pc[i][2] - pc[j][2], pc[i][1] - pc[j][1], ulo,
                           uhi, cand, c);
    }
    for (i = 0; i < c; i++) {
        double u = cand[i], top = floor_;
        for (j = 0; j < n; j++) {
            double p = pc[j][0] * u + pc[j][1] / u + pc[j][2];
            top = top > p ? top : p;
        }
        best = best < top ? best : top;
    }
    return best;
}

static double cone_radius_estimate(double ab[2][2], int planes, double ulo, double uhi,
                                   const double *prm)
{
    double Tc = prm[TC], C1 = cosh(prm[TMIN] / Tc), S1 = sinh(prm[TMIN] / Tc), pc[12][3],
           floor_ = 0.0, s = S1 / (C1 + 1.0), pl[12];
    int k;
    for (k = 0; k < planes; k++) {
        double a = ab[k][0], b = ab[k][1], f;
        int j = 6 * k;
        cone_plane(prm, k, pl);
        f = pl[0] > -pl[1] ? pl[0] : -pl[1];
        floor_ = floor_ > f ? floor_ : f;
        pc[j][0] = a, pc[j][1] = b, pc[j][2] = 0.0;
        pc[j + 1][0] = -a, pc[j + 1][1] = -b, pc[j + 1][2] = 0.0;
        pc[j + 2][0] = s * a, pc[j + 2][1] = -s * b, pc[j + 2][2] = 0.0;
        pc[j + 3][0] = S1 * a, pc[j + 3][1] = -S1 * b, pc[j + 3][2] = -C1 * pl[1];
        pc[j + 4][0] = -s * a, pc[j + 4][1] = s * b, pc[j + 4][2] = 0.0;
        pc[j + 5][0] = -S1 * a, pc[j + 5][1] = S1 * b, pc[j + 5][2] = C1 * pl[0];
    }
    return cone_pieces_min(pc, 6 * planes, floor_, ulo, uhi);
}

static void cone_ab(const double *st, int planes, double Tc, double ab[2][2])
{
    int k;
    for (k = 0; k < planes; k++) {
        ab[k][0] = 0.5 * (st[2 * k] + Tc * st[2 * k + 1]);
        ab[k][1] = 0.5 * (st[2 * k] - Tc * st[2 * k + 1]);
    }
}

/* the least radius >= prm[CONE] of a cone some plan of the state stays inside */
static double cone_least_radius(const double *st, int planes, double lo0, const double *prm)
{
    double Tc = prm[TC], ab[2][2], ulo = exp(lo0 / Tc), uhi = exp(prm[TMAX] / Tc), m = prm[CONE];
    cone_ab(st, planes, Tc, ab);
    if (cone_any_plan(ab, planes, m, prm[TMIN], ulo, uhi, prm))
        return m;
    return cone_edge(CONE_RADIUS, m, INFINITY, cone_radius_estimate(ab, planes, ulo, uhi, prm),
                     ab, planes, NULL, m, ulo, uhi, prm);
}

static double cone_tau(double V, double hi, double m, double Tc)
{
    double A = V - hi, disc, e;
    if (A <= 0.0)
        return INFINITY;
    disc = m * m + A * (V + hi);
    if (disc < 0.0)
        return -INFINITY;
    e = (m + sqrt(disc)) / A;
    return e > 0.0 ? Tc * log(e) : -INFINITY;
}

static double cone_tau_plane(double V, double m, const double *prm, int k)
{
    double pl[12], t1, t2;
    cone_plane(prm, k, pl);
    t1 = cone_tau(V, pl[1] < m ? pl[1] : m, m, prm[TC]);
    t2 = cone_tau(-V, -(pl[0] > -m ? pl[0] : -m), m, prm[TC]);
    return t1 < t2 ? t1 : t2;
}

static double cone_window_top(const double *v1, int planes, double m, const double *prm)
{
    double est = INFINITY, ab[2][2] = {{0.0, 0.0}, {0.0, 0.0}};
    int k;
    if (cone_holds(v1, planes, prm[TMAX], m, prm))
        return prm[TMAX];
    for (k = 0; k < planes; k++) {
        double t = cone_tau_plane(prm[TC] * v1[k], m, prm, k);
        est = est < t ? est : t;
    }
    return cone_edge(CONE_WINDOW, prm[TMIN], prm[TMAX], est, ab, planes, v1, m, 0.0, 0.0, prm);
}

static double cone_T0_of(double u, double ulo, double uhi, double lo0, double T_max, double Tc)
{
    double T;
    if (u == ulo)
        return lo0;
    if (u == uhi)
        return T_max;
    T = Tc * log(u);
    T = T > lo0 ? T : lo0;
    return T < T_max ? T : T_max;
}

/* the sequential stage 1 inside the cone of radius m */
static double cone_stage1(const double *st, int planes, double lo0, double m, const double *prm)
{
    double Tc = prm[TC], ab[2][2], ulo = exp(lo0 / Tc), uhi = exp(prm[TMAX] / Tc), win[2][2],
           iv[2 + 16][2], P = 0.0, Q = 0.0, R = 0.0, S = 0.0, best = INFINITY, best_u, pl[12];
    int n_iv, k, i, j;
    cone_ab(st, planes, Tc, ab);
    cone_windows(cosh(prm[TMIN] / Tc), sinh(prm[TMIN] / Tc), m, prm, planes, win);
    n_iv = cone_intervals(ab, planes, m, win, Tc, ulo, uhi, iv);
    for (k = 0; k < planes; k++) {
        double c4[4];
        cone_plane(prm, k, pl);
        coeffs_to(ab[k][0], ab[k][1], pl[2], pl[3], pl[8], pl[9], Tc, &c4[0], &c4[1], &c4[2],
                  &c4[3]);
        P += c4[0];
        Q += c4[1];
        R += c4[2];
        S += c4[3];
    }
    best_u = n_iv == 0 ? ulo : iv[0][0];
    for (i = 0; i < n_iv; i++) {
        double r1 = 0.0, r2 = 0.0;
        int n = quartic_minima(P, Q, R, S, iv[i][0], iv[i][1], &r1, &r2);
        for (j = 0; j < n + 2; j++) {
            double u = j == n ? iv[i][0] : (j == n + 1 ? iv[i][1] : (j == 0 ? r1 : r2)), f = 0.0;
            for (k = 0; k < planes; k++) {
                double x1 = ab[k][0] * u + ab[k][1] / u, v1 = (ab[k][0] * u - ab[k][1] / u) / Tc;
                cone_plane(prm, k, pl);
                f += pl[2] * sq(x1 - pl[8]) + pl[3] * sq(v1 - pl[9]);
            }
            if (f < best) {
                best = f;
                best_u = u;
            }
        }
    }
    return cone_T0_of(best_u, ulo, uhi, lo0, prm[TMAX], Tc);
}

/* one plane's least-squares foothold clipped to its box and the cone's bounds */
static double cone_foothold_of(double v1, double C1, double S1, double m, double lo, double hi,
                               double qx, double qv, double tx, double tv, double Tc)
{
    double TSv = Tc * S1 * v1, l2 = (TSv - m) / C1, h2 = (TSv + m) / C1;
    lo = lo > -m ? lo : -m;
    lo = lo > l2 ? lo : l2;
    hi = hi < m ? hi : m;
    hi = hi < h2 ? hi : h2;
    return clip(p_ls_to(v1, C1, S1, qx, qv, tx, tv, Tc), lo, hi);
}

/* the sequential (Q-weighted) foothold of plane k inside the cone */
static double cone_foothold(double v1, double C1, double S1, double m, const double *prm, int k)
{
    double pl[12];
    cone_plane(prm, k, pl);
    return cone_foothold_of(v1, C1, S1, m, pl[0], pl[1], pl[6], pl[7], pl[10], pl[11], prm[TC]);
}

static double cone_stage2_value(const double *v1, int planes, double T1, double m,
                                const double *prm)
{
    double Tc = prm[TC], C1 = cosh(T1 / Tc), S1 = sinh(T1 / Tc), J = 0.0, pl[12];
    int k;
    for (k = 0; k < planes; k++) {
        double p, x2, w2;
        cone_plane(prm, k, pl);
        p = cone_foothold_of(v1[k], C1, S1, m, pl[0], pl[1], pl[6], pl[7], pl[10], pl[11], Tc);
        propagate(-p, v1[k], C1, S1, Tc, &x2, &w2);
        J += pl[4] * sq(x2 - pl[10]) + pl[5] * sq(w2 - pl[11]);
    }
    return J;
}

/* the sequential stage 2 inside the cone of radius m (_search.cone_stage2) */
static double cone_stage2(const double *v1, int planes, double m, const double *prm)
{
    double T_min = prm[TMIN], hi = cone_window_top(v1, planes, m, prm), grid[N_SEQ_GRID],
           vals[N_SEQ_GRID], keys[N_SEQ_GRID], best_T1, best_f, pm[N_PARAMS_3D];
    int cand[N_SEQ_GRID], order[N_REFINE], nc = 0, ib = 0, i, j, nr;
    if (!(hi > T_min))
        return T_min;
    for (i = 0; i < N_SEQ_GRID; i++) {
        grid[i] = i == N_SEQ_GRID - 1 ? hi : T_min + (hi - T_min) * i / (N_SEQ_GRID - 1);
        vals[i] = cone_stage2_value(v1, planes, grid[i], m, prm);
    }
    for (i = 1; i < N_SEQ_GRID; i++)
        if (vals[i] < vals[ib])
            ib = i;
    best_T1 = grid[ib];
    best_f = vals[ib];
    for (i = 0; i < N_SEQ_GRID; i++) { /* _grid_minima */
        double left = i > 0 ? vals[i - 1] : INFINITY;
        double right = i < N_SEQ_GRID - 1 ? vals[i + 1] : INFINITY;
        if (vals[i] <= left && vals[i] <= right)
            cand[nc++] = i;
    }
    for (j = 0; j < nc; j++)
        keys[j] = vals[cand[j]];
    nr = best_first(keys, nc, N_REFINE, order);
    memcpy(pm, prm, sizeof pm);
    pm[CONE] = m; /* the cone value of brent's (stage2_value, cases -2) */
    for (j = 0; j < nr; j++) {
        int c = cand[order[j]];
        double f, T1 = brent(v1, 2 * planes, pm, grid[c > 0 ? c - 1 : 0],
                             grid[c < N_SEQ_GRID - 1 ? c + 1 : N_SEQ_GRID - 1], -2, &f);
        if (f < best_f) {
            best_f = f;
            best_T1 = T1;
        }
    }
    return best_T1;
}

/* the largest |c - p| of a plan: at the state, the end of this step, the
 * start and the end of the next, in each plane (_cone.plan_reach) */
static double cone_reach(const double *st, int planes, double T0, double T1, const double *feet,
                         double Tc)
{
    double C0 = cosh(T0 / Tc), S0 = sinh(T0 / Tc), C1 = cosh(T1 / Tc), S1 = sinh(T1 / Tc),
           reach = 0.0;
    int k;
    for (k = 0; k < planes; k++) {
        double x1, v1, x2, v2, r;
        propagate(st[2 * k], st[2 * k + 1], C0, S0, Tc, &x1, &v1);
        propagate(-feet[k], v1, C1, S1, Tc, &x2, &v2);
        r = fmax(fmax(fabs(st[2 * k]), fabs(x1)), fmax(fabs(feet[k]), fabs(x2)));
        reach = reach > r ? reach : r;
    }
    return reach;
}

/* whether a plan ends both steps within the cone (_kernels._inside) */
static int cone_plan_inside(const double *st, int planes, const double *out, const double *prm)
{
    double Tc = prm[TC], m = prm[CONE], C0 = cosh(out[0] / Tc), S0 = sinh(out[0] / Tc),
           C1 = cosh(out[1] / Tc), S1 = sinh(out[1] / Tc);
    int j, inside = 1;
    for (j = 0; j < planes; j++) {
        double x1, v1, x2, v2;
        propagate(st[2 * j], st[2 * j + 1], C0, S0, Tc, &x1, &v1);
        propagate(-out[2 + j], v1, C1, S1, Tc, &x2, &v2);
        inside = inside && fabs(x1) <= m && fabs(out[2 + j]) <= m && fabs(x2) <= m;
    }
    return inside;
}

/* the sequential plan inside the cone of radius prm[CONE] (the
 * least-violating one when none is inside): out = T_s0, T_s1, p_x, p_y */
static void solve_sequential_cone(const double *st, int dims, double lo0, const double *prm,
                                  const double g[6][N_SEQ_GRID], double *out)
{
    double free_[N_PARAMS_3D], Tc = prm[TC], m, T0, T1, C0, S0, C1, S1, v[2] = {0.0, 0.0}, x1;
    int planes = dims / 2, j;
    memcpy(free_, prm, sizeof free_);
    free_[CONE] = INFINITY;
    solve_sequential(st, dims, lo0, free_, g, out);
    if (cone_plan_inside(st, planes, out, prm))
        return;
    m = cone_least_radius(st, planes, lo0, prm);
    T0 = cone_stage1(st, planes, lo0, m, prm);
    C0 = cosh(T0 / Tc);
    S0 = sinh(T0 / Tc);
    for (j = 0; j < planes; j++)
        propagate(st[2 * j], st[2 * j + 1], C0, S0, Tc, &x1, &v[j]);
    T1 = cone_stage2(v, planes, m, prm);
    C1 = cosh(T1 / Tc);
    S1 = sinh(T1 / Tc);
    out[0] = T0;
    out[1] = T1;
    out[3] = 0.0;
    for (j = 0; j < planes; j++)
        out[2 + j] = cone_foothold(v[j], C1, S1, m, prm, j);
}

/* --- the policy (lutserve._policy.Policy.query) ---------------------------- */

/* The table's answer for the (mirrored) state q[0..dims): the reason code
 * and the fields in r (Policy._lookup); q is not changed. */
static int lookup(const st_table *t, const double *state, double t_elapsed, double lo0,
                  double vq, double vyq, double muq, double *r)
{
    double q[MAX_AXES];
    int d, dims = t->state_dims, face;
    /* the state as it is where the axes are the state's (a copy of it here
     * was a libc memcpy call, a fifth of a 3-D table answer) */
    if (t->naxes == 2)
        return interp2(&t->grid, state, lo0, r);
    if (t->naxes == dims)
        return interp(&t->grid, t->nfields, state, lo0, r);
    for (d = 0; d < dims; d++)
        q[d] = state[d];
    /* on the face t_elapsed = T_min: the axes but t_elapsed */
    face = t->has_face && (t_elapsed < 0.0 || lo0 == 0.0);
    if (t->has_t && !face)
        q[d++] = t_elapsed < 0.0 ? t->prm[TMIN] : fmin(t_elapsed, t->prm[TMIN]);
    if (t->has_v)
        q[d++] = vq;
    if (t->has_vy)
        q[d++] = vyq;
    if (t->has_mu)
        q[d] = muq;
    return interp(face ? &t->face : &t->grid, t->nfields, q, lo0, r);
}

/* A 3-D query's plan at its elapsed-time bound lo0 (Policy, lutgen._touchdown):
 * where the cell of q (in the domain) certifies it and the touchdown cell
 * of the end-of-step velocities is clear, r = (lo0, T_s1, p_x, p_y) from
 * the touchdown table and OK; else ELAPSED_BOUND, r unchanged. */
static int at_bound(const st_table *t, const double *q, double lo0, double *r)
{
    const st_grid *g = &t->grid;
    size_t cbase = 0;
    double frac, v[2], r2[4], C, S, Tc = t->prm[TC];
    int d;
    for (d = 0; d < 4; d++) {
        long i = cell4(g, d, q[d], &frac); /* the cell interp4 took */
        if (i < 0)
            return ELAPSED_BOUND;
        cbase += (size_t)i * g->cs[d];
    }
    if (!(lo0 >= t->elapsed_from[cbase]))
        return ELAPSED_BOUND;
    C = cosh(lo0 / Tc);
    S = sinh(lo0 / Tc);
    v[0] = S * q[0] / Tc + C * q[1];
    v[1] = S * q[2] / Tc + C * q[3];
    if (interp2(&t->td, v, -1.0, r2) != OK)
        return ELAPSED_BOUND;
    r[0] = lo0;
    r[1] = r2[0];
    r[2] = r2[1];
    r[3] = r2[2];
    return OK;
}

#if defined(__GNUC__) || defined(__clang__)
#define ST_NOINLINE __attribute__((noinline))
#else
#define ST_NOINLINE
#endif

/* The plan of a query that st_query checked (the policy's rules in full) */
static ST_NOINLINE int plan(const st_table *t, const double *state, double t_elapsed,
                            double v_d, double v_y, double mu, int stance, st_plan *out);

int st_query(const st_table *t, const double *state, double t_elapsed, double v_d, int stance,
             st_plan *out)
{
    return st_query_cmd(t, state, t_elapsed, v_d, NAN, stance, out);
}

int st_query_cmd(const st_table *t, const double *state, double t_elapsed, double v_d,
                 double v_y, int stance, st_plan *out)
{
    return st_query_mu(t, state, t_elapsed, v_d, v_y, NAN, stance, out);
}

int st_query_mu(const st_table *t, const double *state, double t_elapsed, double v_d,
                double v_y, double mu, int stance, st_plan *out)
{
    int dims, d;
    /* A valid query (every check below passes) of a 3-D table on its state
     * axes, without t_elapsed, at the table's own speed: plan comes to
     * interp4 at the (mirrored) state. Before the checks and without plan's
     * frame: both cost a tenth of the answer. */
    if (t && state && out && t->naxes == 4 && t->state_dims == 4 && t_elapsed < 0.0
        && isnan(v_d) && isnan(v_y) && isnan(mu) && isinf(t->mu)
        && (stance == 0 || (stance == 1 && t->prm[VY] == 0.0))
        && isfinite(state[0])
        && isfinite(state[1]) && isfinite(state[2]) && isfinite(state[3])) {
        double q[4], r[4], sign = stance == 1 ? -1.0 : 1.0;
        q[0] = state[0];
        q[1] = state[1];
        q[2] = sign * state[2];
        q[3] = sign * state[3];
        if (interp4(&t->grid, q, -1.0, r) == OK) {
            out->T_s0 = r[0];
            out->T_s1 = r[1];
            out->p_x = r[2];
            out->p_y = sign * r[3];
            out->source = ST_SOURCE_TABLE;
            out->reason = ST_REASON_NONE;
            return 0;
        }
    }
    if (!t || !state || !out) {
        fail("st_query: %s is NULL", !t ? "the table" : (!state ? "state" : "out"));
        return 1;
    }
    dims = t->state_dims;
    for (d = 0; d < dims; d++)
        if (!isfinite(state[d])) {
            fail("st_query: state[%d] is not finite", d);
            return 1;
        }
    if (!isfinite(t_elapsed)) {
        fail("st_query: t_elapsed must be finite (negative for none)");
        return 1;
    }
    if (isinf(v_d)) {
        fail("st_query: v_d must be finite (NaN for the table's own)");
        return 1;
    }
    if (isinf(v_y) || (dims == 2 && !isnan(v_y))) {
        fail(dims == 2 ? "st_query: a 2-D table takes no v_y (NaN)"
                       : "st_query: v_y must be finite (NaN for the table's own)");
        return 1;
    }
    if (!isnan(mu) && !(isfinite(mu) && mu > 0.0)) {
        fail("st_query: mu must be > 0 and finite (NaN for the table's own, or none)");
        return 1;
    }
    if (stance != 0 && stance != 1) {
        fail("st_query: stance must be 0 (right) or 1 (left), got %d", stance);
        return 1;
    }
    if (stance == 1 && dims == 2) {
        fail("st_query: a 2-D table takes stance 0 only");
        return 1;
    }
    return plan(t, state, t_elapsed, v_d, v_y, mu, stance, out);
}

/* The lateral targets of the periodic gait with step width w_d and lateral
 * speed v_y, as LipParams3D computes them (docs/solvers.md), into prm. */
static void lateral_targets(double *prm, double v_y)
{
    double Tc = prm[TC], th = tanh(prm[TSD] / (2.0 * Tc));
    double s0 = 0.5 * prm[WD], s1 = prm[WD] / (2.0 * Tc) * th;
    double u = v_y * prm[TSD], d0 = 0.5 * u, d1 = u / (2.0 * Tc) / th;
    prm[YR] = s0 + d0;
    prm[VYR] = s1 + d1;
    prm[YL] = -s0 + d0;
    prm[VYL] = -s1 + d1;
    prm[VY] = v_y;
}

static int plan(const st_table *t, const double *state, double t_elapsed, double v_d,
                double v_y, double mu, int stance, st_plan *out)
{
    double q[MAX_AXES], r[4], sign = stance == 1 ? -1.0 : 1.0, lo0, vq, vyq = 0.0, muq;
    int dims = t->state_dims, d, code, own_v, own_vy = 1, own_mu = isnan(mu);
    lo0 = t_elapsed < 0.0 ? -1.0 : fmax(t->prm[TMIN] - t_elapsed, 0.0);
    /* the cone of the query: its mu, or the table's own (inf: none) */
    muq = own_mu ? t->mu : mu;
    own_v = isnan(v_d);
    vq = own_v ? t->prm[VD] : v_d;
    if (dims == 4) {
        /* a left stance is read, and solved, at -v_y (Policy._mirrored) */
        own_vy = isnan(v_y) && (stance == 0 || t->prm[VY] == 0.0);
        vyq = sign * (isnan(v_y) ? t->prm[VY] : v_y);
    }
    q[0] = state[0];
    q[1] = state[1];
    if (dims == 4) {
        q[2] = sign * state[2]; /* the mirror image of a left stance */
        q[3] = sign * state[3];
    }
    code = -1;
    if ((!own_v && !t->has_v && vq != t->prm[VD])
        || (!own_vy && !t->has_vy && vyq != t->prm[VY])
        || (!own_mu && !t->has_mu && isfinite(t->mu) && mu != t->mu)) {
        /* another command than the table's single one (a mu on a table
         * without a cone is kept where the plans stay inside, below) */
        code = OUT_OF_DOMAIN;
    } else if (lo0 > 0.0 && (t->has_t || dims == 4)) {
        /* Policy's default time_shift: the plan tau = lo0 later, without a
         * bound, T_s0 longer by tau (docs/policy.md) */
        double qs[MAX_AXES], C = cosh(lo0 / t->prm[TC]), S = sinh(lo0 / t->prm[TC]);
        for (d = 0; d < dims; d += 2)
            propagate(q[d], q[d + 1], C, S, t->prm[TC], &qs[d], &qs[d + 1]);
        code = lookup(t, qs, -1.0, -1.0, vq, vyq, muq, r);
        if (code == OK && lo0 + r[0] <= t->prm[TMAX])
            r[0] = lo0 + r[0];
        else
            code = -1;
    }
    if (code < 0)
        code = lookup(t, q, t_elapsed, lo0, vq, vyq, muq, r);
    if (code == ELAPSED_BOUND && t->has_td)
        code = at_bound(t, q, lo0, r);
    /* with a cone, the table's plan only while it stays inside (Policy's
     * friction_cone): a table without one, where its plan is the cone's
     * optimum too; one with a cone, interpolated, within CONE_ABS */
    if (code == OK && isfinite(muq)
        && cone_reach(q, dims / 2, r[0], r[1], r + 2, t->prm[TC]) - muq * t->z_c
               > (isinf(t->mu) ? CONE_ROUNDING : CONE_ABS))
        code = FRICTION_CONE;
    if (code == OK) {
        out->T_s0 = r[0];
        out->T_s1 = r[1];
        out->p_x = r[2];
        out->p_y = dims == 4 ? sign * r[3] : 0.0;
        out->source = ST_SOURCE_TABLE;
        out->reason = ST_REASON_NONE;
        return 0;
    } else {
        double prm[N_PARAMS_3D], s[4];
        memcpy(prm, t->prm, sizeof prm);
        if (!own_v) { /* x_d follows from v_d (eq. Xd), as LipParams computes it */
            prm[XD] = prm[TC] * tanh(prm[TSD] / (2.0 * prm[TC])) * vq;
            prm[VD] = vq;
        }
        if (!own_vy) /* the targets of the (mirrored) lateral speed */
            lateral_targets(prm, vyq);
        if (isinf(muq)) {
            solve_sequential(q, dims, t_elapsed < 0.0 ? 0.0 : lo0, prm, t->seq_grid, s);
        } else {
            if (!own_mu) /* the cone of the query's mu (own: the table's, in prm) */
                prm[CONE] = mu * t->z_c;
            solve_sequential_cone(q, dims, t_elapsed < 0.0 ? 0.0 : lo0, prm, t->seq_grid, s);
        }
        out->T_s0 = s[0];
        out->T_s1 = s[1];
        out->p_x = s[2];
        out->p_y = dims == 4 ? sign * s[3] : 0.0;
        out->source = ST_SOURCE_LIVE;
        out->reason = code;
    }
    return 0;
}
