#pragma once
// The library is built with -fvisibility=hidden: only what is marked FWVR_API is part of
// its ABI (nm -D libfwvr.so lists nothing else of fwvr).
#if defined(FWVR_STATIC_INTERNAL)
#define FWVR_API
#else
#define FWVR_API __attribute__((visibility("default")))
#endif
