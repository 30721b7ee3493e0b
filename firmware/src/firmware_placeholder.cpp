// Placeholder so the library exists before its first module lands.
namespace pmc { int firmware_placeholder() { return 0; } }
