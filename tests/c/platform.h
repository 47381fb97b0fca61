/* Small file-system helpers the C tests need on POSIX and on Windows, taking UTF-8 paths (as the
 * C API does). On Windows they go through the wide-character API, so a test can check that the
 * library wrote a file under exactly the Unicode name it was given (not the ANSI code page's
 * reading of the UTF-8 bytes). */
#ifndef DP_TEST_PLATFORM_H
#define DP_TEST_PLATFORM_H

#include <stdio.h>
#include <string.h>

#if defined(_WIN32)
#define WIN32_LEAN_AND_MEAN
#include <windows.h>
#include <direct.h>
#include <io.h>
#include <wchar.h>
#define DP_SEP "\\"

static inline void dp_test_wide(const char *utf8, wchar_t *out, int cap) {
    if (MultiByteToWideChar(CP_UTF8, MB_ERR_INVALID_CHARS, utf8, -1, out, cap) == 0) out[0] = 0;
}
static inline int dp_test_mkdir(const char *p) {
    wchar_t w[MAX_PATH];
    dp_test_wide(p, w, MAX_PATH);
    return _wmkdir(w);
}
static inline int dp_test_rmdir(const char *p) {
    wchar_t w[MAX_PATH];
    dp_test_wide(p, w, MAX_PATH);
    return _wrmdir(w);
}
static inline FILE *dp_test_fopen(const char *p, const char *mode) {
    wchar_t w[MAX_PATH], m[8];
    dp_test_wide(p, w, MAX_PATH);
    dp_test_wide(mode, m, 8);
    return _wfopen(w, m);
}
static inline int dp_test_remove(const char *p) {
    wchar_t w[MAX_PATH];
    dp_test_wide(p, w, MAX_PATH);
    return _wremove(w);
}
/* Entries in directory p other than . and .., or -1. */
static inline int dp_test_count_entries(const char *p) {
    wchar_t w[MAX_PATH];
    char pat[MAX_PATH];
    snprintf(pat, sizeof pat, "%s\\*", p);
    dp_test_wide(pat, w, MAX_PATH);
    WIN32_FIND_DATAW fd;
    HANDLE h = FindFirstFileW(w, &fd);
    if (h == INVALID_HANDLE_VALUE) return -1;
    int n = 0;
    do {
        if (wcscmp(fd.cFileName, L".") != 0 && wcscmp(fd.cFileName, L"..") != 0) n++;
    } while (FindNextFileW(h, &fd));
    FindClose(h);
    return n;
}
#else
#include <dirent.h>
#include <sys/stat.h>
#include <unistd.h>
#define DP_SEP "/"

static inline int dp_test_mkdir(const char *p) { return mkdir(p, 0700); }
static inline int dp_test_rmdir(const char *p) { return rmdir(p); }
static inline FILE *dp_test_fopen(const char *p, const char *mode) { return fopen(p, mode); }
static inline int dp_test_remove(const char *p) { return remove(p); }
static inline int dp_test_count_entries(const char *p) {
    DIR *d = opendir(p);
    if (d == NULL) return -1;
    int n = 0;
    struct dirent *e;
    while ((e = readdir(d)) != NULL)
        if (strcmp(e->d_name, ".") != 0 && strcmp(e->d_name, "..") != 0) n++;
    closedir(d);
    return n;
}
#endif

#endif
