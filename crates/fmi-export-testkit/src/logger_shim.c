/* The test kit's fmi2CallbackLogger: a real variadic C function, as the FMI 2.0 type is. It
 * formats the message printf-style, as an importer does, and hands the finished text to a
 * fixed-arity Rust function (recorder.rs). */
#include <stdarg.h>
#include <stdio.h>

/* Longer than any message the layer sends (fmi_export::logger::MESSAGE_CAPACITY, 1024 bytes),
 * so that a cut would show as a message of the wrong length, not pass unnoticed. */
#define SHIM_CAPACITY 4096

void fmi_export_testkit_receive(void *env, const char *instance, int status,
                                const char *category, const char *format,
                                const char *message);

void fmi_export_testkit_logger(void *env, const char *instance, int status,
                               const char *category, const char *format, ...) {
    char message[SHIM_CAPACITY];
    va_list args;
    va_start(args, format);
    int n = vsnprintf(message, sizeof message, format, args);
    va_end(args);
    if (n < 0) {
        message[0] = '\0';
    }
    fmi_export_testkit_receive(env, instance, status, category, format, message);
}
