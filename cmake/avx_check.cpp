// Configure-time check (CMakeLists.txt, GRANJET_AVX): exits 0 when this machine runs AVX2.
int main() { return __builtin_cpu_supports("avx2") ? 0 : 1; }
