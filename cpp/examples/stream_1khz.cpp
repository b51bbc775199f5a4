// Placeholder for the 1 kHz streaming example (written with the solver).
int main() { return 0; }
