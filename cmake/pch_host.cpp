// An empty source: the host of a precompiled header that other targets reuse (CMakeLists.txt,
// tests/CMakeLists.txt), so that none of them waits for another whole target to build first.
