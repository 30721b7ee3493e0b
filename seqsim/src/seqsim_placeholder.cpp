// Placeholder so the library exists before its first module lands.
namespace pmc { int seqsim_placeholder() { return 0; } }
