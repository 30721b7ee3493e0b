// Placeholder so the library exists before its first module lands.
namespace pmc { int phantoms_placeholder() { return 0; } }
