/*
 * st_check: drives the exported library for tests/test_export.py, built with
 * -fsanitize=address,undefined so that any memory error or undefined
 * behaviour fails the test.
 *
 *   st_check open FILE...        one line per file: "OK <dims>" or "NULL <st_error()>"
 *   st_check query TABLE IN OUT  IN: rows of (state..., t_elapsed, v_d, stance, mu)
 *                                as doubles (st_query_mu, v_y the table's own);
 *                                OUT: rows of (T_s0, T_s1, p_x, p_y, source, reason)
 *                                as doubles
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "steptiming.h"

static int cmd_open(int argc, char **argv)
{
    int i;
    for (i = 0; i < argc; i++) {
        st_table *t = st_open(argv[i]);
        if (t) {
            printf("OK %d\n", st_state_dims(t));
            st_close(t);
        } else {
            printf("NULL %s\n", st_error());
        }
    }
    return 0;
}

static int cmd_query(const char *table, const char *in, const char *out)
{
    st_table *t = st_open(table);
    FILE *fi, *fo;
    int dims, k;
    double row[8];
    if (!t) {
        fprintf(stderr, "%s\n", st_error());
        return 1;
    }
    dims = st_state_dims(t);
    fi = fopen(in, "rb");
    fo = fopen(out, "wb");
    if (!fi || !fo)
        return 1;
    while (fread(row, sizeof(double), (size_t)dims + 4, fi) == (size_t)dims + 4) {
        st_plan p;
        double res[6];
        if (st_query_mu(t, row, row[dims], row[dims + 1], NAN, row[dims + 3],
                        (int)row[dims + 2], &p) != 0) {
            fprintf(stderr, "st_query: %s\n", st_error());
            return 1;
        }
        res[0] = p.T_s0;
        res[1] = p.T_s1;
        res[2] = p.p_x;
        res[3] = p.p_y;
        res[4] = p.source;
        res[5] = p.reason;
        for (k = 0; k < 6; k++)
            if (fwrite(&res[k], sizeof(double), 1, fo) != 1)
                return 1;
    }
    fclose(fi);
    fclose(fo);
    st_close(t);
    return 0;
}

int main(int argc, char **argv)
{
    if (argc >= 2 && strcmp(argv[1], "open") == 0)
        return cmd_open(argc - 2, argv + 2);
    if (argc == 5 && strcmp(argv[1], "query") == 0)
        return cmd_query(argv[2], argv[3], argv[4]);
    fprintf(stderr, "usage: st_check open FILE... | st_check query TABLE IN OUT\n");
    return 2;
}
