/*
 * steptiming: the step-timing policy of a lutgen table, in C99.
 *
 * Written by `lutgen export TABLE.zarr --out DIR` beside DIR/table.bin (the
 * table's arrays, flags, axes and parameters); docs/export.md documents the
 * API, the file format and a complete example. Depends on libm only.
 *
 * The rules are those of lutserve's Policy(live="sequential"): interpolate
 * the table where it is safe, else solve live with the sequential solver,
 * for the first reason that applies (out_of_domain, critical_line,
 * foothold_bound, flagged_cell, elapsed_bound; with a friction cone, the
 * query's mu or the table's own, friction_cone in a cell on the cone's edge
 * and where the table's plan leaves the cone); a 3-D table with a
 * touchdown table answers a query at its elapsed-time bound from it where
 * its cell certifies that (docs/policy.md).
 *
 * Thread safety: an st_table is read-only after st_open; st_query may be
 * called from any number of threads at once. st_error is per thread.
 * Memory: st_open allocates the table once; st_query never allocates.
 */
#ifndef STEPTIMING_H
#define STEPTIMING_H

#ifdef __cplusplus
extern "C" {
#endif

/* BEGIN written by lutgen export from lutgen's definitions: do not edit */
/* The table.bin format version this library reads. */
#define ST_FORMAT_VERSION 7

/* Where a plan came from. */
enum { ST_SOURCE_TABLE = 0, ST_SOURCE_LIVE = 1 };

/* Why a plan was solved live, in the order of precedence. */
enum {
    ST_REASON_NONE = 0,
    ST_REASON_OUT_OF_DOMAIN = 1,
    ST_REASON_CRITICAL_LINE = 2,
    ST_REASON_FOOTHOLD_BOUND = 3,
    ST_REASON_FLAGGED_CELL = 4,
    ST_REASON_ELAPSED_BOUND = 5,
    ST_REASON_FRICTION_CONE = 6,
    ST_REASON_PUSH = 7
};
/* END written by lutgen export */

typedef struct st_table st_table;

/* One plan: remaining and next step durations [s], the next foothold
 * relative to the CoM at touchdown, sagittal and lateral (positive to the
 * left, whatever the stance) [m]; 2-D tables answer p_y = 0 and p_x = p. */
typedef struct {
    double T_s0, T_s1, p_x, p_y;
    int source; /* ST_SOURCE_* */
    int reason; /* ST_REASON_* */
} st_plan;


/* Open and validate a table.bin (magic, version, sizes, checksum, values).
 * NULL on any error; st_error() then says why. */
st_table *st_open(const char *path);

/* Why the last failed call of this thread failed ("" if none did). */
const char *st_error(void);

/* 2: states are (x, xdot); 4: (x, xdot, y, ydot). */
int st_state_dims(const st_table *t);

/* The plan for one state.
 *   state      st_state_dims(t) numbers: x [m], xdot [m/s] (y [m], ydot [m/s])
 *   t_elapsed  time already spent in the current step [s]; negative: none
 *   v_d        speed command [m/s]; NaN: the table's own
 *   stance     0 right, 1 left (2-D tables: 0 only)
 * Returns 0, or nonzero for bad input (a NULL pointer, a non-finite state,
 * t_elapsed or v_d, an unknown stance) with *out untouched. */
int st_query(const st_table *t, const double *state, double t_elapsed, double v_d,
             int stance, st_plan *out);

/* st_query with the lateral speed command too (3-D tables):
 *   v_y        lateral speed [m/s], positive to the left; NaN: the table's own.
 *              A left stance reads the table at -v_y (docs/solvers.md).
 * st_query(t, s, te, v_d, stance, out) is st_query_cmd(..., v_d, NAN, ...). */
int st_query_cmd(const st_table *t, const double *state, double t_elapsed, double v_d,
                 double v_y, int stance, st_plan *out);

/* st_query_cmd with the floor's friction too:
 *   mu         friction coefficient [1], > 0: the plan keeps the CoM within
 *              mu z_c of the stance foot over this step and the next (the
 *              friction cone, docs/solvers.md); the table's plan where it
 *              stays inside, else solved live inside the cone (reason
 *              ST_REASON_FRICTION_CONE). A table with a mu axis reads it
 *              there (off the axis: ST_REASON_OUT_OF_DOMAIN); one with a
 *              single mu of its own answers another live (the same).
 *              NaN: the table's own cone, or none on a table without one.
 * st_query_cmd(..., v_y, stance, out) is st_query_mu(..., v_y, NAN, stance, out). */
int st_query_mu(const st_table *t, const double *state, double t_elapsed, double v_d,
                double v_y, double mu, int stance, st_plan *out);

/* Free a table (NULL is allowed). */
void st_close(st_table *t);

/* The table's content hash (lutgen's table_hash, 64 hex digits). */
const char *st_table_hash(const st_table *t);

#ifdef __cplusplus
}
#endif

#endif /* STEPTIMING_H */
