// Configure-time check (CMakeLists.txt, GRANJET_AVX): exits 0 when this machine runs AVX.
int main() { return __builtin_cpu_supports("avx") ? 0 : 1; }
