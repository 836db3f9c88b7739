// PLACEHOLDER: the owner replaces this file.
