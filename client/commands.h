/* commands.h: the subcommands of the `meshtune` client. Each takes the arguments after the
 * program name (argv[0] is the subcommand) and returns the process exit status. */
#ifndef CLIENT_COMMANDS_H
#define CLIENT_COMMANDS_H

int cmd_score(int argc, char **argv);

#endif
