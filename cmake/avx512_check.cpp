// Configure-time check (CMakeLists.txt, GRANJET_AVX512): exits 0 when this machine runs AVX-512F
// and FMA (Eigen asks for FMA beside AVX-512F).
int main() { return __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("fma") ? 0 : 1; }
