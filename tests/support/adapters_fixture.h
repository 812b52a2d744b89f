/* adapters_fixture.h: a small adapter description in the form jobspec_validate takes
 * (proto/jobspec.h, the workers' describe answers): formats and script check as the gmsh and
 * netgen workers describe them (tests/test_worker_gmsh.c and test_worker_netgen.c pin those),
 * a gmsh-like space with every parameter type, relative lengths, an "also_accepted"
 * categorical value and start designs (one naming a parameter the space lacks), and a
 * netgen-like one with its own recommended set and no starts. Shared
 * by tests/test_jobspec.c and tests/fuzz/fuzz_rpc.c so the fuzzer explores what the tests pin. */
#ifndef TESTS_SUPPORT_ADAPTERS_FIXTURE_H
#define TESTS_SUPPORT_ADAPTERS_FIXTURE_H

static const char test_adapters_json[] =
    "{\"gmsh\": {\"version\": \"4.8.4\", \"script_check\": \"geo\","
    " \"formats\": [\"geo\", \"step\", \"stp\", \"brep\", \"iges\", \"igs\"],"
    " \"parameters\": ["
    "  {\"name\": \"Mesh.MeshSizeFactor\", \"type\": \"real\", \"min\": 0.05, \"max\": 20,"
    "   \"default\": 1, \"relative\": true, \"meaning\": \"\"},"
    "  {\"name\": \"Mesh.MeshSizeMax\", \"type\": \"real\", \"min\": 0, \"max\": 1e22,"
    "   \"default\": 1e22, \"relative\": true, \"meaning\": \"\"},"
    "  {\"name\": \"Mesh.Smoothing\", \"type\": \"int\", \"min\": 0, \"max\": 20,"
    "   \"default\": 1, \"meaning\": \"\"},"
    "  {\"name\": \"Mesh.Algorithm\", \"type\": \"categorical\", \"values\": [1, 2, 5, 6],"
    "   \"also_accepted\": [8], \"default\": 6, \"meaning\": \"\"},"
    "  {\"name\": \"Mesh.RecombineAll\", \"type\": \"bool\", \"default\": false,"
    "   \"meaning\": \"\"}],"
    " \"starts\": ["
    "  {\"Mesh.Algorithm\": 5, \"Mesh.MeshSizeMax\": {\"relative\": 1.2}, \"Mesh.Smoothing\": 4},"
    "  {\"Mesh.Colour\": 1, \"Mesh.Smoothing\": 2},"
    "  {\"Mesh.Algorithm\": 1, \"Mesh.RecombineAll\": true}]},"
    " \"netgen\": {\"version\": \"6.2\", \"formats\": [\"in2d\"], \"script_check\": null,"
    " \"recommended\":"
    "  [{\"name\": \"grading\", \"min\": 0.1, \"max\": 0.9}],"
    " \"parameters\": ["
    "  {\"name\": \"grading\", \"type\": \"real\", \"min\": 0.01, \"max\": 0.99,"
    "   \"default\": 0.3, \"relative\": false, \"meaning\": \"\"},"
    "  {\"name\": \"quad\", \"type\": \"bool\", \"default\": true, \"meaning\": \"\"}]}}";

#endif
