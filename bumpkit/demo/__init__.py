"""What `bumpkit demo` shows beyond the commands themselves: the course contact sheet."""
