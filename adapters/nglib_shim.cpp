// nglib_shim.cpp: the only C++ in meshtune, a thin extern "C" layer over nglib's 2D mesher.
//
// It converts exceptions into error strings and keeps netgen's printing off stdout; it holds no
// policy (parameter ranges, geometry validation and the mesh model live in adapters/netgen.c).

#include "nglib_shim.h"

#include <dlfcn.h>
#include <climits>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <iostream>
#include <new>

// Debian's nglib.h declares its API at global scope, but libnglib defines it inside
// `namespace nglib` (netgen's own nglib.cpp includes the header inside that namespace), so the
// header must be included the same way for the names to link.
namespace nglib {
#include <nglib.h>
}

// netgen's message plumbing (libmesh, libngcore). nglib exports no header for these; their
// declarations in netgen 6.2.1905 are `extern DLL_HEADER ostream * mycout, * myerr;`,
// `extern DLL_HEADER int printmessage_importance;` and `extern NGCORE_API std::ostream* testout;`.
namespace netgen {
extern std::ostream *mycout;
extern std::ostream *myerr;
extern int printmessage_importance;
} // namespace netgen
namespace ngcore {
extern std::ostream *testout;
} // namespace ngcore

// Ng_LoadGeometry_2D() returns `new netgen::SplineGeometry2d`, and nglib 6.2.1905 has no call to
// delete one. Its deleting destructor (Itanium ABI "D0": runs the destructor chain, then the
// matching operator delete) is exported by libgeom2d, so we call that symbol directly; it takes
// `this` as its only argument. Without it every unloaded geometry would leak.
extern "C" void ngshim_splinegeometry2d_delete(void *self)
    __asm__("_ZN6netgen16SplineGeometry2dD0Ev");

#if defined(__SANITIZE_ADDRESS__)
// LeakSanitizer, in sanitizer builds only: netgen 6.2.1905's static initialisers register its
// classes for archiving (ngcore::RegisterClassForArchive<...>, run by the dynamic loader before
// main) and keep names from ngcore::Demangle(), which never frees the buffer __cxa_demangle
// returns: 34 leaks, 992 bytes, at every start, all inside netgen. This built-in suppression
// names that one netgen function, so a leak of ours (whose stack never passes through it) is
// still reported. Extra suppressions still work through LSAN_OPTIONS=suppressions=FILE.
extern "C" const char *__lsan_default_suppressions(void)
{
    return "leak:ngcore::Demangle\n";
}
// The match needs the whole allocation stack, and the default frame-pointer unwinder stops at
// the first libstdc++ frame (built without frame pointers), above ngcore::Demangle. The slower
// unwinder costs this worker under a second per sanitizer test. print_suppressions=0 keeps the
// "Suppressions used" table off stderr at every exit. ASAN_OPTIONS can still override both.
extern "C" const char *__asan_default_options(void)
{
    return "fast_unwind_on_malloc=0:print_suppressions=0";
}
#endif

struct ngshim_geometry {
    nglib::Ng_Geometry_2D *ng;
};

struct ngshim_mesh {
    nglib::Ng_Mesh *ng;
    int np, ne, nseg;
};

namespace {

// A stream with no buffer: writes to it set badbit and go nowhere.
std::ostream null_stream(nullptr);

void set_err(char *err, size_t errlen, const char *what, const char *detail)
{
    if (err && errlen)
        std::snprintf(err, errlen, "%s%s%s", what, detail && *detail ? ": " : "",
                      detail ? detail : "");
}

} // namespace

extern "C" int ngshim_init(int verbosity, char *err, size_t errlen)
{
    try {
        nglib::Ng_Init(); // sets mycout = &cout, myerr = &cerr; overridden just below
        netgen::mycout = &std::cerr;
        netgen::myerr = &std::cerr;
        netgen::printmessage_importance = verbosity;
        // testout is netgen's debug log (a buffer-less stream by default, a "test.out" file in
        // some builds): make sure it writes nowhere. Its old buffer, if any, is not ours.
        if (ngcore::testout)
            ngcore::testout->rdbuf(nullptr);
        else
            ngcore::testout = &null_stream;
        // Ng_GenerateMesh_2D() prints "N elements, M points" with `cout <<` regardless of the
        // message level. When silent, std::cout loses its buffer (writes go nowhere); otherwise
        // it shares stderr's. Either way no stray std::cout use in netgen reaches fd 1. This
        // touches only C++ iostreams: C stdio's stdout is unaffected.
        std::cout.rdbuf(verbosity > 0 ? std::cerr.rdbuf() : nullptr);
        return 0;
    } catch (const std::exception &e) {
        set_err(err, errlen, "netgen initialisation failed", e.what());
    } catch (...) {
        set_err(err, errlen, "netgen initialisation failed", "unknown C++ exception");
    }
    return -1;
}

extern "C" void ngshim_exit(void)
{
    try {
        nglib::Ng_Exit();
    } catch (...) {
    }
}

extern "C" void ngshim_version(char *buf, size_t len)
{
    if (!buf || !len)
        return;
    std::snprintf(buf, len, "unknown");
    // The shared object's real name is libnglib.so.<version> (e.g. libnglib.so.6.2.1905).
    Dl_info info;
    if (!dladdr(reinterpret_cast<void *>(&nglib::Ng_GetNP_2D), &info) || !info.dli_fname)
        return;
    char real[PATH_MAX];
    if (!realpath(info.dli_fname, real))
        return;
    const char *base = std::strrchr(real, '/');
    base = base ? base + 1 : real;
    const char *tag = "libnglib.so.";
    if (std::strncmp(base, tag, std::strlen(tag)) == 0 && base[std::strlen(tag)])
        std::snprintf(buf, len, "%s", base + std::strlen(tag));
}

extern "C" void ngshim_defaults(struct ngshim_params *p)
{
    nglib::Ng_Meshing_Parameters mp;
    p->maxh = mp.maxh;
    p->minh = mp.minh;
    p->grading = mp.grading;
    p->elementsperedge = mp.elementsperedge;
    p->elementspercurve = mp.elementspercurve;
    p->quad_dominated = mp.quad_dominated;
    p->optsteps_2d = mp.optsteps_2d;
}

extern "C" int ngshim_geometry_load(const char *path, ngshim_geometry **out, char *err,
                                    size_t errlen)
{
    *out = nullptr;
    ngshim_geometry *g = nullptr;
    try {
        g = new ngshim_geometry{nullptr};
        g->ng = nglib::Ng_LoadGeometry_2D(path);
        if (!g->ng) {
            delete g;
            set_err(err, errlen, path, "netgen could not load this geometry");
            return -1;
        }
        *out = g;
        return 0;
    } catch (const std::exception &e) {
        // netgen's exceptions already name the file ("Input file 'x' not available!").
        set_err(err, errlen, path, e.what());
    } catch (...) {
        set_err(err, errlen, path, "unknown C++ exception while loading");
    }
    delete g; // g->ng is null here: Ng_LoadGeometry_2D threw before returning it
    return -1;
}

extern "C" void ngshim_geometry_free(ngshim_geometry *g)
{
    if (!g)
        return;
    try {
        if (g->ng)
            ngshim_splinegeometry2d_delete(g->ng);
    } catch (...) {
    }
    delete g;
}

extern "C" int ngshim_mesh_generate(ngshim_geometry *g, const struct ngshim_params *p,
                                    ngshim_mesh **out, char *err, size_t errlen)
{
    *out = nullptr;
    nglib::Ng_Mesh *ng = nullptr;
    try {
        // A fresh object has every other member at nglib's defaults; Transfer_Parameters()
        // (called by Ng_GenerateMesh_2D) copies all of them into netgen's global mparam.
        nglib::Ng_Meshing_Parameters mp;
        mp.maxh = p->maxh;
        mp.minh = p->minh;
        mp.grading = p->grading;
        mp.elementsperedge = p->elementsperedge;
        mp.elementspercurve = p->elementspercurve;
        mp.quad_dominated = p->quad_dominated;
        mp.optsteps_2d = p->optsteps_2d;
        nglib::Ng_Result r = nglib::Ng_GenerateMesh_2D(g->ng, &ng, &mp);
        if (r != nglib::NG_OK || !ng) {
            if (ng)
                nglib::Ng_DeleteMesh(ng);
            char detail[32];
            std::snprintf(detail, sizeof detail, "Ng_Result %d", (int)r);
            set_err(err, errlen, "netgen 2D meshing failed", detail);
            return -1;
        }
        ngshim_mesh *m = new ngshim_mesh{ng, 0, 0, 0};
        m->np = nglib::Ng_GetNP_2D(ng);
        m->ne = nglib::Ng_GetNE_2D(ng);
        m->nseg = nglib::Ng_GetNSeg_2D(ng);
        *out = m;
        return 0;
    } catch (const std::exception &e) {
        set_err(err, errlen, "netgen 2D meshing failed", e.what());
    } catch (...) {
        set_err(err, errlen, "netgen 2D meshing failed", "unknown C++ exception");
    }
    // ng is set only if the throw came after Ng_GenerateMesh_2D returned (our own allocation).
    // When netgen itself throws ("meshing failed"), the Mesh it allocated is never handed back
    // and stays allocated inside netgen: a leak we cannot reach (see the LSan note in
    // adapters/netgen.c).
    if (ng) {
        try {
            nglib::Ng_DeleteMesh(ng);
        } catch (...) {
        }
    }
    return -1;
}

extern "C" void ngshim_mesh_free(ngshim_mesh *m)
{
    if (!m)
        return;
    try {
        nglib::Ng_DeleteMesh(m->ng);
    } catch (...) {
    }
    delete m;
}

extern "C" int ngshim_mesh_npoints(ngshim_mesh *m)
{
    return m->np;
}

extern "C" int ngshim_mesh_nelems(ngshim_mesh *m)
{
    return m->ne;
}

extern "C" int ngshim_mesh_nsegments(ngshim_mesh *m)
{
    return m->nseg;
}

extern "C" int ngshim_mesh_point(ngshim_mesh *m, int i, double xy[2])
{
    if (i < 1 || i > m->np)
        return -1;
    try {
        nglib::Ng_GetPoint_2D(m->ng, i, xy);
        return 0;
    } catch (...) {
        return -1;
    }
}

static int elem_nodes(int type)
{
    switch (type) {
    case NGSHIM_TRIG: return 3;
    case NGSHIM_QUAD: return 4;
    case NGSHIM_TRIG6: return 6;
    case NGSHIM_QUAD6: return 6;
    case NGSHIM_QUAD8: return 8;
    default: return 0;
    }
}

extern "C" int ngshim_mesh_elem(ngshim_mesh *m, int i, int nodes[NGSHIM_ELEM_MAX_NODES],
                                int *nnodes, int *domain)
{
    if (i < 1 || i > m->ne)
        return -1;
    try {
        int matnum = 0;
        int type = (int)nglib::Ng_GetElement_2D(m->ng, i, nodes, &matnum);
        *nnodes = elem_nodes(type);
        *domain = matnum;
        return *nnodes ? type : -1;
    } catch (...) {
        return -1;
    }
}

extern "C" int ngshim_mesh_segment(ngshim_mesh *m, int i, int nodes[2], int *edge)
{
    if (i < 1 || i > m->nseg)
        return -1;
    try {
        int edgenr = 0;
        nglib::Ng_GetSegment_2D(m->ng, i, nodes, &edgenr);
        *edge = edgenr;
        return 0;
    } catch (...) {
        return -1;
    }
}
