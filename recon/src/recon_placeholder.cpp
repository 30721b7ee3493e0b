// Placeholder so the library exists before its first module lands.
namespace pmc { int recon_placeholder() { return 0; } }
