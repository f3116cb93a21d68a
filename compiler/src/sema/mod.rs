//! Semantic analysis: AST → IR. Name resolution across imports, type checking with
//! broadcasting, uniform/varying inference, constant evaluation, inlining of every `fn`,
//! unrolling of every `for`, if-conversion of every `if`, and dead-code removal.
