/* main.c: `meshtune`, the command-line client: dispatches to one subcommand. */
#include <stdio.h>
#include <string.h>

#include "commands.h"

static const struct {
    const char *name;
    int (*run)(int argc, char **argv);
    const char *what;
} commands[] = {
    {"score", cmd_score, "score a mesh file with the paper's quality metric"},
};

static void usage(FILE *f)
{
    size_t i;
    fprintf(f, "usage: meshtune COMMAND [ARGS...]   (meshtune COMMAND --help for more)\n\n");
    for (i = 0; i < sizeof(commands) / sizeof(commands[0]); i++)
        fprintf(f, "  %-10s %s\n", commands[i].name, commands[i].what);
}

int main(int argc, char **argv)
{
    size_t i;

    if (argc < 2 || !strcmp(argv[1], "-h") || !strcmp(argv[1], "--help")) {
        usage(argc < 2 ? stderr : stdout);
        return argc < 2 ? 1 : 0;
    }
    for (i = 0; i < sizeof(commands) / sizeof(commands[0]); i++)
        if (!strcmp(argv[1], commands[i].name))
            return commands[i].run(argc - 1, argv + 1);
    fprintf(stderr, "meshtune: unknown command '%s'\n\n", argv[1]);
    usage(stderr);
    return 1;
}
