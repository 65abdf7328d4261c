/* bcryptprimitives.dll for wine 8.0, test-only: Rust's standard library on Windows takes its
 * random bytes (HashMap seeds) from ProcessPrng in bcryptprimitives.dll, which Windows 10 and
 * later have and wine 8.0 does not. This DLL, placed beside the test host, exports ProcessPrng
 * through bcrypt's BCryptGenRandom, which wine has. The FMUs themselves are not changed. */
#include <windows.h>
#include <bcrypt.h>

__declspec(dllexport) BOOL WINAPI ProcessPrng(PBYTE data, SIZE_T length) {
    return BCryptGenRandom(NULL, data, (ULONG)length, BCRYPT_USE_SYSTEM_PREFERRED_RNG) == 0;
}
