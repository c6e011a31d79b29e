/* marv_scenario_check FILE...: validate scenario files, one line per case.
 * Exit 0 if every file is valid, 2 otherwise (bad usage, unreadable file, invalid scenario). */
#include <stdio.h>
#include <string.h>

#include "marv_sim/scenario.h"

int main(int argc, char **argv)
{
    int i, status = 0;
    if (argc < 2 || strcmp(argv[1], "--help") == 0 || strcmp(argv[1], "-h") == 0) {
        fprintf(argc < 2 ? stderr : stdout,
                "usage: marv_scenario_check FILE...\n"
                "Checks scenario files; prints one line per case. Exit 0 = all valid, 2 = "
                "an error.\n");
        return argc < 2 ? 2 : 0;
    }
    for (i = 1; i < argc; ++i) {
        marv_sim_scenario_set set;
        char err[1024];
        size_t k;
        int rc = marv_sim_scenario_load_file(argv[i], &set, err, sizeof(err));
        if (rc != 0) {
            fprintf(stderr, "%s\n", err);
            status = 2;
            continue;
        }
        for (k = 0; k < set.count; ++k) {
            char line[256];
            marv_sim_scenario_describe(&set.cases[k], line, sizeof(line));
            printf("ok: %s\n", line);
        }
        marv_sim_scenario_set_free(&set);
    }
    return status;
}
