/* Test-only shim for running the Windows DLL under Wine 8: Rust's std (1.78+) takes random bytes
 * from bcryptprimitives.dll!ProcessPrng, which every Windows 10/11 (and the HoloLens 2's Windows
 * Holographic) has but Wine 8's builtin bcryptprimitives.dll does not export. Placed beside the
 * test executables only; never shipped. Built by ./test.sh with x86_64-w64-mingw32-gcc. */
#include <windows.h>
#include <ntsecapi.h> /* RtlGenRandom = advapi32!SystemFunction036 */

__declspec(dllexport) BOOL WINAPI ProcessPrng(PBYTE data, SIZE_T len) {
    while (len > 0) {
        ULONG n = len > 0x40000000u ? 0x40000000u : (ULONG)len;
        if (!RtlGenRandom(data, n)) return FALSE;
        data += n;
        len -= n;
    }
    return TRUE;
}
