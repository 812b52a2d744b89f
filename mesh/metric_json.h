/* metric_json.h: the metric's statistics, settings and scores as JSON (jansson).
 *
 * One spelling of every field for the worker protocol, the daemon's store and `meshtune score
 * --json`, so a statistic means the same thing wherever it travels.
 */
#ifndef MESH_METRIC_JSON_H
#define MESH_METRIC_JSON_H

#include <stddef.h>

#include <jansson.h>

#include "metric.h"

/* Raw statistics as an object of numbers (means/deviations null where they do not apply), and
 * "regions": [{"kind", the raw counts of that kind}] when regional metrics were measured.
 * Returns a new reference, NULL on allocation failure. */
json_t *metric_stats_to_json(const struct metric_stats *st);

/* Reads what metric_stats_to_json wrote. Returns 0, or MESH_EINVAL with a message naming the
 * field that is missing or not a number. */
int metric_stats_from_json(const json_t *j, struct metric_stats *st, char *err, size_t errlen);

/* Updates *s from an object {"size", "max_edge", "weights": {...}, "typical": {...},
 * "regions": [...]}; fields left out keep their value ("regions" replaces the whole list).
 * Unknown fields, non-numbers, negative weights, typical values equal to the perfect value and
 * malformed regions (regions.h; a field another kind takes, a missing required field, a name
 * longer than REGION_NAME_MAX - 1) are refused with a message naming the field. */
int metric_settings_from_json(const json_t *j, struct metric_settings *s, char *err,
                              size_t errlen);
/* New reference. "regions" only when there are any. */
json_t *metric_settings_to_json(const struct metric_settings *s);
/* Just the regional metric definitions, in the "regions" spelling (an array, empty if none):
 * what the daemon adds to a clone key and sends to a worker. New reference, NULL on ENOMEM. */
json_t *metric_regions_to_json(const struct metric_settings *s);
/* A number naming the region definitions, for keys that take numbers only (the daemon's clone
 * key): 0 without regions, else 1 + 52 bits of the SHA-256 of their canonical JSON text (equal
 * definitions, equal number); -1 on ENOMEM. */
json_int_t metric_regions_fingerprint(const struct metric_settings *s);

/* The user-facing breakdown: nodes, elements, quads, triangles, inverted, area,
 * aspect_ratio{mean,dev}, corner_angle_excess{mean,dev}, parallel_deviation{mean,dev},
 * element_quality, pattern, element_count, triangle, oversize, invalid, total (terms that do not
 * apply are null), and "regions": [{kind, raw counts, "value"}] when the settings have regional
 * metrics. New reference. */
json_t *metric_report_to_json(const struct metric_stats *st, const struct metric_score *sc);

#endif
