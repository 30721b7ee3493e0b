// Placeholder so the library exists before its first module lands.
namespace pmc { int board_placeholder() { return 0; } }
