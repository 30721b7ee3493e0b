// Placeholder so the library exists before its first module lands.
namespace pmc { int tracker_placeholder() { return 0; } }
