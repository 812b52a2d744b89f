/* rpc_scan.h: a request line of the common shape read without jansson's parser, for
 * rpc_request_decode (proto/rpc.h). Not a JSON parser: it gives up on anything else. */
#ifndef PROTO_RPC_SCAN_H
#define PROTO_RPC_SCAN_H

#include <stddef.h>

#include <jansson.h>

/* The tree json_loadb(line, len, JSON_REJECT_DUPLICATES | JSON_DECODE_ANY) makes of the line
 * (a new reference) when the line is an object of printable-ASCII strings without escapes,
 * integers of at most 18 digits, true, false, null and objects of those (one level deep:
 * params), with no duplicate key; NULL for any other line (and when out of memory): read it
 * with json_loadb then. */
json_t *rpc_scan_request(const char *line, size_t len);

#endif
